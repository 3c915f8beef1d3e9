# Camera models and reprojection (common/src/camera).
soi_gtest(camera_unit_tests LABEL unit
  SOURCES unit/common/camera_models_test.cpp unit/common/camera_reprojection_test.cpp
  LIBS soi::camera soi::ceres_headers)
soi_gtest(camera_stability_tests LABEL stability
  SOURCES stability/camera_stability_test.cpp
  LIBS soi::camera soi::ceres_headers)
soi_benchmark(camera_bench
  SOURCES bench/camera_bench.cpp
  LIBS soi::camera)
# CameraSpec YAML files and JSON values (common/src/camera/camera_spec_yaml.cpp, _json.cpp).
soi_gtest(camera_spec_yaml_tests LABEL unit
  SOURCES unit/common/camera_spec_yaml_test.cpp unit/common/camera_spec_json_test.cpp
  LIBS soi::camera)
soi_fuzzer(camera_spec_yaml_fuzzer
  SOURCES fuzz/camera_spec_yaml_fuzzer.cpp
  LIBS soi::camera
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/camera_spec_yaml_fuzzer)
# The cylindrical panorama unwrap (common/src/camera/panorama.cpp).
soi_gtest(camera_panorama_tests LABEL unit
  SOURCES unit/common/camera_panorama_test.cpp
  LIBS soi::camera soi::image)
soi_gtest(camera_panorama_stability_tests LABEL stability
  SOURCES stability/camera_panorama_stability_test.cpp
  LIBS soi::camera soi::image)
