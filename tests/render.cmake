# host render: novel-view reconstruction (the proxy warp, image sources, the renderer).
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)

soi_gtest(render_unit_tests LABEL unit
  SOURCES unit/host/render_proxy_warp_test.cpp unit/host/render_renderer_test.cpp unit/host/render_path_file_test.cpp
          unit/host/render_blend_kernel_test.cpp
  LIBS soi::render soi::sim_render soi::camera soi::scene soi::image)
# The kernel tests reach the component's private headers.
target_include_directories(render_unit_tests PRIVATE ${CMAKE_SOURCE_DIR}/host/render)
target_compile_definitions(render_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")

soi_benchmark(render_quality_bench
  SOURCES bench/render_quality_bench.cpp
  LIBS soi::render soi::sim_render soi::scene soi::camera soi::image nlohmann_json::nlohmann_json
       CLI11::CLI11)
if(TARGET render_quality_bench)
  target_compile_definitions(render_quality_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()

soi_benchmark(render_speed_bench
  SOURCES bench/render_speed_bench.cpp
  LIBS soi::render soi::sim_render soi::scene soi::camera soi::image nlohmann_json::nlohmann_json
       opencv_imgproc CLI11::CLI11)
if(TARGET render_speed_bench)
  target_compile_definitions(render_speed_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()

soi_gtest(render_stability_tests LABEL stability
  SOURCES stability/render_stability_test.cpp
  LIBS soi::render soi::camera soi::scene soi::image)

soi_fuzzer(render_path_fuzzer
  SOURCES fuzz/render_path_fuzzer.cpp
  LIBS soi::render
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/render_path_fuzzer)
