# The per-image pose error bound (host/errormodel), against the cart's own estimator.
soi_gtest(errormodel_unit_tests LABEL unit
  SOURCES unit/host/errormodel_test.cpp
  LIBS soi::errormodel soi::cart_tracking soi::fiducial soi::scene soi::camera)
target_compile_definitions(errormodel_unit_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")

# The error-model controller (`soi error-model`'s work) on a synthetic capture dataset.
soi_gtest(errormodel_controller_tests LABEL unit
  SOURCES unit/host/errormodel_controller_test.cpp
  LIBS calibration_synthetic soi::errormodel soi::calibration)
target_compile_definitions(errormodel_controller_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
target_compile_options(errormodel_controller_tests PRIVATE -Wno-null-dereference)

# The office end to end on estimated inputs (calibration, the cart's fixes, bundle, bound), as
# processes: soi-sim-capture and soi.
if(TARGET soi-sim-capture AND TARGET soi)
  soi_gtest(estimated_inputs_tests LABEL hil TIMEOUT 300
    SOURCES hil/estimated_inputs_test.cpp
    LIBS soi::core)
  target_compile_definitions(estimated_inputs_tests PRIVATE
    SOI_SIM_CAPTURE="$<TARGET_FILE:soi-sim-capture>" SOI_CLI="$<TARGET_FILE:soi>")
  add_dependencies(estimated_inputs_tests soi-sim-capture soi)
endif()
