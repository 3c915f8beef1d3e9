# The render controller (`soi render`'s work, host/novel_view) over a small rendered container.
if(TARGET soi::novel_view AND TARGET soi::sea)
  soi_gtest(novel_view_controller_tests LABEL unit TIMEOUT 120
    SOURCES unit/host/novel_view_controller_test.cpp
    LIBS soi::novel_view soi::sea soi::sim_render soi::sim_frames soi::sim_physics)
  target_compile_definitions(novel_view_controller_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
endif()
