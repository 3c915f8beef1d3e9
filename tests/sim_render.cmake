# hw_sim render: built-in scenes and the ray-traced camera.
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)

soi_gtest(sim_render_unit_tests LABEL unit
  SOURCES unit/hw_sim/sim_render_scenes_test.cpp unit/hw_sim/sim_render_texture_test.cpp
          unit/hw_sim/sim_render_renderer_test.cpp unit/hw_sim/sim_render_gallery_test.cpp
  LIBS soi::sim_render soi::scene soi::camera soi::image soi::apriltag)
target_compile_definitions(sim_render_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")

soi_gtest(sim_render_stability_tests LABEL stability
  SOURCES stability/sim_render_stability_test.cpp
  LIBS soi::sim_render soi::scene soi::camera)

soi_benchmark(sim_render_bench
  SOURCES bench/sim_render_bench.cpp
  LIBS soi::sim_render soi::scene soi::camera)
if(TARGET sim_render_bench)
  target_compile_definitions(sim_render_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()
