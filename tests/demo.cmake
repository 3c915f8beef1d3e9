# The demo controller (`soi demo`'s work, host/demo): its options, finding its programs, and a
# failing stage reported by name (a whole demo is the browser test's, tests/browser.cmake).
if(TARGET soi::demo)
  soi_gtest(demo_controller_tests LABEL unit
    SOURCES unit/host/demo_controller_test.cpp
    LIBS soi::demo)
  target_compile_definitions(demo_controller_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
endif()
