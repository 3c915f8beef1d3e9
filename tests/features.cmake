# host features: feature globalization (KLT propagation, greedy labelling, triangulation) and the
# features file.
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)

soi_gtest(features_unit_tests LABEL unit
  SOURCES unit/host/features_test.cpp
  LIBS soi::features soi::render soi::sim_render soi::sim_physics soi::camera soi::scene soi::image)
target_include_directories(features_unit_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_compile_definitions(features_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")

soi_fuzzer(features_file_fuzzer
  SOURCES fuzz/features_file_fuzzer.cpp
  LIBS soi::features
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/features_file_fuzzer)
