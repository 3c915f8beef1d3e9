# The per-image pose error bound (host/errormodel), against the cart's own estimator.
soi_gtest(errormodel_unit_tests LABEL unit
  SOURCES unit/host/errormodel_test.cpp
  LIBS soi::errormodel soi::cart_tracking soi::fiducial soi::scene soi::camera)
target_compile_definitions(errormodel_unit_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
