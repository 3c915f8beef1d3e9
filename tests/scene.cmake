soi_gtest(scene_unit_tests LABEL unit
  SOURCES unit/common/scene_model_test.cpp unit/common/scene_find_test.cpp
  LIBS soi::scene)
soi_gtest(scene_stability_tests LABEL stability
  SOURCES stability/scene_floor_stability_test.cpp
  LIBS soi::scene)
soi_fuzzer(scene_loader_fuzzer
  SOURCES fuzz/scene_loader_fuzzer.cpp
  LIBS soi::scene
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/scene_loader_fuzzer)
