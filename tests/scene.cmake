soi_gtest(scene_unit_tests LABEL unit
  SOURCES unit/common/scene_model_test.cpp unit/common/scene_find_test.cpp
          unit/common/scene_motion_test.cpp
  LIBS soi::scene)
# scene_motion_test loads every built-in scene.
target_compile_definitions(scene_unit_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
soi_gtest(scene_stability_tests LABEL stability
  SOURCES stability/scene_floor_stability_test.cpp stability/scene_motion_stability_test.cpp
  LIBS soi::scene)
soi_fuzzer(scene_loader_fuzzer
  SOURCES fuzz/scene_loader_fuzzer.cpp
  LIBS soi::scene
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/scene_loader_fuzzer)
