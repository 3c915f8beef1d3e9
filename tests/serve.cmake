# Serving a sea over HTTP (host/serve, docs/serving.md): nginx started by the tests on a free
# loopback port, a server that misbehaves on cue for the reader's failures, the parsers of
# what comes from outside (the manifest, the access log) fuzzed, and the load test.
soi_gtest(serve_unit_tests LABEL unit TIMEOUT 180
  SOURCES unit/host/serve_test.cpp
  LIBS soi::serve soi::prefetch soi::sea soi::sim_render soi::sim_frames soi::sim_physics)
target_compile_definitions(serve_unit_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
soi_fuzzer(serve_manifest_fuzzer
  SOURCES fuzz/serve_manifest_fuzzer.cpp
  LIBS soi::serve
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/serve_manifest_fuzzer)

# The load test (tests/load/sea_load.cpp, label `load`): N headless walkers against one nginx.
# ctest runs a short sample on a small sea the fixture captures and compresses (about 35 s);
# scripts/load-test runs the whole sweep (1, 10, 50, 100 walkers) on seas at the paper's density.
if(SOI_BUILD_BENCHMARKS)
  add_executable(sea_load load/sea_load.cpp)
  target_include_directories(sea_load PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/bench)
  target_link_libraries(sea_load PRIVATE soi::serve soi::prefetch soi::sea soi::report
                        soi::navspace soi::core CLI11::CLI11)
  soi_project_target(sea_load)
  soi_bench_out(sea_load)
  target_compile_options(sea_load PRIVATE -Wno-null-dereference)
  add_dependencies(benchmarks sea_load)
  set(soi_load_dir ${CMAKE_BINARY_DIR}/artifacts/load-sample)
  add_test(NAME load_sample_sea
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/load/make_sample_sea.sh
      $<TARGET_FILE:soi-sim-capture> $<TARGET_FILE:soi> ${soi_load_dir})
  set_tests_properties(load_sample_sea PROPERTIES LABELS load TIMEOUT 300
    FIXTURES_SETUP load_sea)
  add_test(NAME load_sample
    COMMAND $<TARGET_FILE:sea_load> --sea 512=${soi_load_dir}/sea.soi --walkers 1,10
      --seconds 6 --budget-mb 32 --out ${soi_load_dir}/run --expect-no-misses)
  # Real time: alone, so the walkers' frames are not late for another test's load.
  set_tests_properties(load_sample PROPERTIES LABELS load TIMEOUT 300 RUN_SERIAL TRUE
    FIXTURES_REQUIRED load_sea)
endif()
