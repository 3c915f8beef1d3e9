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

soi_benchmark(feature_warp_bench
  SOURCES bench/feature_warp_bench.cpp
  LIBS soi::features soi::render soi::report soi::sim_render soi::scene soi::camera soi::image
       nlohmann_json::nlohmann_json CLI11::CLI11 yaml-cpp)
if(TARGET feature_warp_bench)
  target_compile_definitions(feature_warp_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
  target_include_directories(feature_warp_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
endif()

soi_gtest(features_stability_tests LABEL stability
  SOURCES stability/features_stability_test.cpp
  LIBS soi::features soi::render soi::sim_render soi::sim_physics soi::camera soi::scene soi::image)
target_include_directories(features_stability_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_compile_definitions(features_stability_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
