# The capture dataset format (common/src/dataset).
soi_gtest(dataset_unit_tests LABEL unit
  SOURCES unit/common/dataset_format_test.cpp unit/common/dataset_io_test.cpp
  LIBS soi::dataset)
soi_gtest(dataset_stability_tests LABEL stability
  SOURCES stability/dataset_crash_test.cpp
  LIBS soi::dataset
  TIMEOUT 120)
target_include_directories(dataset_stability_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
soi_fuzzer(dataset_index_fuzzer
  SOURCES fuzz/dataset_index_fuzzer.cpp
  LIBS soi::dataset
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/dataset_index_fuzzer)
soi_benchmark(dataset_bench
  SOURCES bench/dataset_bench.cpp
  LIBS soi::dataset)
# Power loss and failing calls at every operation of the writer, on the simulator's disk.
if(SOI_PART_SIM)
  soi_gtest(dataset_power_loss_tests LABEL stability
    SOURCES stability/dataset_power_loss_test.cpp
    LIBS soi::dataset soi::sim_disk
    TIMEOUT 300)
  target_include_directories(dataset_power_loss_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
endif()
