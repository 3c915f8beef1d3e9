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
