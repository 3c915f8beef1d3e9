# Predictive prefetching (host/prefetch): the cut invariants, the bandwidth limiter, failures of
# reads and decodes, extreme viewers; Table 3 of vis2002 as a benchmark on the gallery scene.
soi_gtest(prefetch_unit_tests LABEL unit TIMEOUT 120
  SOURCES unit/host/prefetch_test.cpp
  LIBS soi::prefetch soi::navspace soi::dataset soi::core)
soi_gtest(prefetch_stability_tests LABEL stability TIMEOUT 120
  SOURCES stability/prefetch_stability_test.cpp
  LIBS soi::prefetch soi::navspace soi::dataset soi::core)

# Table 3 (a plain program: it prints the table and writes JSON and SVG; `benchmarks` builds it).
if(SOI_BUILD_BENCHMARKS AND TARGET soi::sea)
  add_executable(prefetch_table3_bench bench/prefetch_table3_bench.cpp)
  target_link_libraries(prefetch_table3_bench PRIVATE soi::prefetch soi::sea soi::sim_render
                        soi::sim_frames soi::sim_physics soi::scene soi::camera soi::image
                        soi::navspace soi::dataset soi::core CLI11::CLI11)
  target_compile_definitions(prefetch_table3_bench PRIVATE
                             SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
  soi_project_target(prefetch_table3_bench)
  soi_bench_out(prefetch_table3_bench)
  add_dependencies(benchmarks prefetch_table3_bench)
  # Table 3 on containers of `soi compress` at the paper's density (scripts/bench-table3).
  add_executable(prefetch_table3_real_bench bench/prefetch_table3_real_bench.cpp)
  target_link_libraries(prefetch_table3_real_bench PRIVATE soi::prefetch soi::sea soi::navspace
                        soi::core CLI11::CLI11)
  soi_project_target(prefetch_table3_real_bench)
  soi_bench_out(prefetch_table3_real_bench)
  # GCC 12 reports -Wnull-dereference inside libstdc++'s vector<string> growth once CLI11's
  # detail::split is inlined here (/usr/include/CLI/StringTools.hpp): not this code's.
  set_source_files_properties(bench/prefetch_table3_real_bench.cpp PROPERTIES COMPILE_OPTIONS
                              "-Wno-null-dereference")
  add_dependencies(benchmarks prefetch_table3_real_bench)
endif()

# The prefetcher over a real container of host/sea.
if(TARGET soi::sea)
  soi_gtest(prefetch_sea_tests LABEL unit TIMEOUT 120
    SOURCES unit/host/prefetch_sea_test.cpp
    LIBS soi::prefetch soi::sea soi::render soi::sim_render soi::sim_frames soi::sim_physics)
  target_compile_definitions(prefetch_sea_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
endif()

# The prefetcher over whatever a sea container parser accepts.
if(TARGET soi::sea)
  soi_fuzzer(prefetch_tree_fuzzer
    SOURCES fuzz/prefetch_tree_fuzzer.cpp
    LIBS soi::prefetch soi::sea
    CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/prefetch_tree_fuzzer)
endif()
