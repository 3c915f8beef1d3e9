# host vdgm: view-dependent geometry modification (the Poisson depth expansion and smoothing).
soi_gtest(vdgm_unit_tests LABEL unit
  SOURCES unit/host/vdgm_depth_test.cpp
  LIBS soi::vdgm)
target_include_directories(vdgm_unit_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)

soi_gtest(vdgm_stability_tests LABEL stability
  SOURCES stability/vdgm_stability_test.cpp
  LIBS soi::vdgm)
target_include_directories(vdgm_stability_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)

soi_benchmark(vdgm_bench
  SOURCES bench/vdgm_bench.cpp
  LIBS soi::vdgm soi::report CLI11::CLI11 nlohmann_json::nlohmann_json)

set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)
soi_gtest(vdgm_close_up_tests LABEL unit TIMEOUT 600
  SOURCES unit/host/vdgm_close_up_test.cpp
  LIBS soi::vdgm soi::eval soi::sim_render soi::sim_objects soi::scene soi::camera soi::image soi::opencv)
target_include_directories(vdgm_close_up_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_compile_definitions(vdgm_close_up_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")

soi_benchmark(close_up_bench
  SOURCES bench/close_up_bench.cpp
  LIBS soi::vdgm soi::eval soi::sim_render soi::sim_objects soi::scene soi::camera soi::image soi::report
       soi::opencv CLI11::CLI11 nlohmann_json::nlohmann_json)
if(TARGET close_up_bench)
  target_include_directories(close_up_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
  target_compile_definitions(close_up_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
  # nlohmann::json accessors trip GCC 12's -Wnull-dereference (a false positive, as elsewhere).
  target_compile_options(close_up_bench PRIVATE -Wno-null-dereference)
endif()

# `soi-sim object-capture` and `soi close-up` as processes (when both are part of the build).
if(TARGET soi AND TARGET soi-sim)
  soi_gtest(vdgm_cli_tests LABEL unit TIMEOUT 600
    SOURCES unit/host/vdgm_cli_test.cpp
    LIBS nlohmann_json::nlohmann_json)
  target_compile_definitions(vdgm_cli_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}"
                                                     SOI_CLI_PATH="$<TARGET_FILE:soi>"
                                                     SOI_SIM_PATH="$<TARGET_FILE:soi-sim>")
  target_compile_options(vdgm_cli_tests PRIVATE -Wno-null-dereference)
  add_dependencies(vdgm_cli_tests soi soi-sim)
endif()

soi_fuzzer(object_capture_fuzzer
  SOURCES fuzz/object_capture_fuzzer.cpp
  LIBS soi::vdgm
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/object_capture_fuzzer)
