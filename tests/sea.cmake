# The multiresolution compression tree (host/sea, docs/compression.md).
set(SOI_SEA_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)
soi_gtest(sea_unit_tests LABEL unit
  SOURCES unit/host/sea_tree_test.cpp unit/host/sea_container_test.cpp
  LIBS soi::sea soi::sim_render soi::sim_frames soi::sim_physics)
target_compile_definitions(sea_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SEA_SCENES_DIR}")
soi_gtest(sea_stability_tests LABEL stability
  SOURCES stability/sea_tree_stability_test.cpp
  LIBS soi::sea soi::sim_render soi::sim_frames soi::sim_physics)
target_compile_definitions(sea_stability_tests PRIVATE SOI_SCENES_DIR="${SOI_SEA_SCENES_DIR}")
soi_fuzzer(sea_container_fuzzer
  SOURCES fuzz/sea_container_fuzzer.cpp
  LIBS soi::sea
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/sea_container_fuzzer)
# The compression figures on a capture run (a plain program: it drives ffmpeg and writes JSON and
# HTML; docs/compression.md says how to run it).
if(SOI_BUILD_BENCHMARKS)
  add_executable(sea_compression_bench bench/sea_compression_bench.cpp)
  target_link_libraries(sea_compression_bench PRIVATE soi::sea soi::dataset soi::run
    soi::image soi::scene CLI11::CLI11 nlohmann_json::nlohmann_json)
  soi_project_target(sea_compression_bench)
  soi_bench_out(sea_compression_bench)
  target_compile_options(sea_compression_bench PRIVATE -Wno-null-dereference)
  add_dependencies(benchmarks sea_compression_bench)
endif()
