# host render: novel-view reconstruction (the proxy warp, image sources, the renderer).
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)

soi_gtest(render_unit_tests LABEL unit
  SOURCES unit/render_proxy_warp_test.cpp unit/render_renderer_test.cpp
  LIBS soi::render soi::sim_render soi::camera soi::scene soi::image)
target_compile_definitions(render_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
