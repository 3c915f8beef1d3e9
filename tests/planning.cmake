# Fiducial planning (host/planning) on the office scene, verified with the cart's estimator.
soi_gtest(planning_unit_tests LABEL unit TIMEOUT 300
  SOURCES unit/host/planning_test.cpp
  LIBS soi::planning soi::errormodel soi::cart_tracking soi::fiducial soi::scene soi::camera)
target_compile_definitions(planning_unit_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")

# The plan checked by a rendered capture (the simulator's ray tracer, the cart's detector).
soi_gtest(planning_verify_tests LABEL unit TIMEOUT 300
  SOURCES unit/host/planning_verify_test.cpp
  LIBS soi::eval soi::planning soi::scene soi::camera)
target_compile_definitions(planning_verify_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")

# The planning controller (`soi plan-fiducials`' work) on the office scene, with a stand-in check.
soi_gtest(planning_controller_tests LABEL unit TIMEOUT 300
  SOURCES unit/host/planning_controller_test.cpp
  LIBS soi::planning soi::scene soi::camera nlohmann_json::nlohmann_json)
target_compile_definitions(planning_controller_tests PRIVATE
  SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes"
  SOI_TEST_SCENES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/scenes"
  SOI_CART_CONFIG_DIR="${CMAKE_SOURCE_DIR}/cart/daemon/config")
target_compile_options(planning_controller_tests PRIVATE -Wno-null-dereference)
