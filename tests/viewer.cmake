# The walkthrough viewer (host/viewer, `soi walk`): the walk state machine and its files, the
# capture-dataset view source against the ray tracer, and a screenshot of the window under Xvfb.
soi_gtest(viewer_unit_tests LABEL unit TIMEOUT 120
  SOURCES unit/host/viewer_walk_state_test.cpp
  LIBS soi::viewer soi::geometry soi::core)
soi_gtest(viewer_stability_tests LABEL stability TIMEOUT 120
  SOURCES stability/viewer_walk_stability_test.cpp
  LIBS soi::viewer soi::geometry soi::core)
# Builds a small capture with soi-sim-capture, so the simulator must be there.
if(TARGET soi-sim-capture AND TARGET soi)
  soi_gtest(viewer_source_tests LABEL unit TIMEOUT 120
    SOURCES unit/host/viewer_source_test.cpp
    LIBS soi::viewer soi::render soi::sim_render soi::scene soi::camera soi::image soi::core)
  target_compile_definitions(viewer_source_tests PRIVATE
    SOI_SIM_CAPTURE="$<TARGET_FILE:soi-sim-capture>" SOI_CLI="$<TARGET_FILE:soi>"
    SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  add_dependencies(viewer_source_tests soi-sim-capture soi)
endif()
soi_fuzzer(viewer_input_fuzzer
  SOURCES fuzz/viewer_input_fuzzer.cpp
  LIBS soi::viewer
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/viewer_input_fuzzer)

# The viewer on a compressed sea through the prefetcher's cut (a small container built in the
# test from ray-traced gallery frames): accuracy against the ray tracer, cache states under a
# tight budget, `soi walk SEA.soi --headless` (PNGs, mp4), the Xvfb screenshot; and the
# stability cases (far outside the hull, a budget for the root alone, a corrupt image).
if(TARGET soi::sea AND TARGET soi)
  soi_gtest(viewer_sea_tests LABEL unit TIMEOUT 120
    SOURCES unit/host/viewer_sea_test.cpp
    LIBS soi::viewer soi::sea soi::render soi::sim_render soi::sim_frames soi::sim_physics
      soi::scene soi::camera soi::image soi::core)
  target_compile_definitions(viewer_sea_tests PRIVATE SOI_CLI="$<TARGET_FILE:soi>"
    SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  target_include_directories(viewer_sea_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
  add_dependencies(viewer_sea_tests soi)
  soi_gtest(viewer_sea_stability_tests LABEL stability TIMEOUT 120
    SOURCES stability/viewer_sea_stability_test.cpp
    LIBS soi::viewer soi::sea soi::render soi::sim_render soi::sim_frames soi::sim_physics
      soi::scene soi::camera soi::image soi::core)
  target_compile_definitions(viewer_sea_stability_tests PRIVATE
    SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  target_include_directories(viewer_sea_stability_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
endif()
# `soi walk SEA.soi`'s reading of a container: whatever the container parser accepts.
if(TARGET soi::sea)
  soi_fuzzer(viewer_sea_fuzzer
    SOURCES fuzz/viewer_sea_fuzzer.cpp
    LIBS soi::viewer soi::sea
    CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/viewer_sea_fuzzer)
  target_compile_definitions(viewer_sea_fuzzer PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
endif()
