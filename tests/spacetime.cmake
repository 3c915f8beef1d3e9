# host spacetime: free-viewpoint, free-time video from unsynchronised cameras (rig.json, time
# offsets from audio, the navigation space, correspondence fields, colour correction, the
# renderer, trajectories). Synthetic rigs, tracks and frames built in code (support/
# spacetime_synthetic.hpp); the CLI test runs soi-sim multi-video and soi spacetime.
soi_gtest(spacetime_unit_tests LABEL unit
  SOURCES unit/host/spacetime_rig_test.cpp unit/host/spacetime_sync_test.cpp
          unit/host/spacetime_navigation_test.cpp unit/host/spacetime_render_test.cpp
          unit/host/spacetime_trajectory_test.cpp
  LIBS soi::spacetime soi::opencv nlohmann_json::nlohmann_json)
# nlohmann::json accessors trip GCC 12's -Wnull-dereference (a false positive, as elsewhere).
set_source_files_properties(unit/host/spacetime_rig_test.cpp
  PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

soi_gtest(spacetime_stability_tests LABEL stability
  SOURCES stability/spacetime_stability_test.cpp
  LIBS soi::spacetime)

soi_fuzzer(spacetime_rig_fuzzer
  SOURCES fuzz/spacetime_rig_fuzzer.cpp
  LIBS soi::spacetime
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/spacetime_rig_fuzzer)
soi_fuzzer(spacetime_trajectory_fuzzer
  SOURCES fuzz/spacetime_trajectory_fuzzer.cpp
  LIBS soi::spacetime
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/spacetime_trajectory_fuzzer)

# `soi-sim multi-video` and `soi spacetime` as processes (when both are part of the build).
if(TARGET soi AND TARGET soi-sim)
  soi_gtest(spacetime_cli_tests LABEL unit TIMEOUT 300
    SOURCES unit/host/spacetime_cli_test.cpp
    LIBS soi::media nlohmann_json::nlohmann_json)
  target_compile_definitions(spacetime_cli_tests PRIVATE
    SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes"
    SOI_CLI_PATH="$<TARGET_FILE:soi>"
    SOI_SIM_PATH="$<TARGET_FILE:soi-sim>")
  target_compile_options(spacetime_cli_tests PRIVATE -Wno-null-dereference)
  add_dependencies(spacetime_cli_tests soi soi-sim)
endif()

# The figures of docs/spacetime.md: offsets, novel-view PSNR against the fields' run time per
# rig and DIS preset, the colour correction, render speed at 940 x 560.
soi_benchmark(spacetime_bench
  SOURCES bench/spacetime_bench.cpp
  LIBS soi::spacetime soi::eval soi::sim_dynamic soi::scene soi::media soi::report CLI11::CLI11
       nlohmann_json::nlohmann_json)
if(TARGET spacetime_bench)
  target_include_directories(spacetime_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
  target_compile_definitions(spacetime_bench PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  target_compile_options(spacetime_bench PRIVATE -Wno-null-dereference)
endif()
