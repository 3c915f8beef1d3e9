# host calibration: the observation model, intrinsic calibration, bundle adjustment; synthetic
# problems with ground truth (tests/unit/calibration_synthetic.*) for tests and the benchmark.
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)

add_library(calibration_synthetic STATIC support/calibration_synthetic.cpp)
target_include_directories(calibration_synthetic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/unit)
target_link_libraries(calibration_synthetic PUBLIC soi::calibration soi::scene soi::camera soi::dataset)
soi_project_target(calibration_synthetic)
# nlohmann::json accessors trip GCC 12's -Wnull-dereference (false positive, see host/calibration).
target_compile_options(calibration_synthetic PRIVATE -Wno-null-dereference)

soi_gtest(calibration_unit_tests LABEL unit TIMEOUT 600
  SOURCES unit/host/calibration_problem_test.cpp unit/host/calibration_intrinsics_test.cpp
          unit/host/calibration_bundle_test.cpp unit/host/calibration_image_circle_test.cpp
  LIBS calibration_synthetic soi::calibration)
target_compile_definitions(calibration_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
target_compile_options(calibration_unit_tests PRIVATE -Wno-null-dereference)

soi_gtest(calibration_stability_tests LABEL stability TIMEOUT 600
  SOURCES stability/calibration_stability_test.cpp
  LIBS calibration_synthetic soi::calibration)
target_compile_definitions(calibration_stability_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")

soi_benchmark(calibration_bench
  SOURCES bench/calibration_bench.cpp
  LIBS calibration_synthetic soi::calibration)
if(TARGET calibration_bench)
  target_compile_definitions(calibration_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()

# The `soi calibrate` and `soi bundle` commands as processes (when the CLI is part of the build).
if(TARGET soi)
  soi_gtest(calibration_cli_tests LABEL unit TIMEOUT 600
    SOURCES unit/host/calibration_cli_test.cpp
    LIBS calibration_synthetic soi::calibration)
  target_compile_definitions(calibration_cli_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}"
                                                           SOI_CLI_PATH="$<TARGET_FILE:soi>")
  target_compile_options(calibration_cli_tests PRIVATE -Wno-null-dereference)
  add_dependencies(calibration_cli_tests soi)
endif()

# A few frames of the generator against the simulator's renderer and libapriltag.
if(TARGET soi::sim_render)
  soi_gtest(calibration_render_tests LABEL unit TIMEOUT 600
    SOURCES unit/host/calibration_render_test.cpp
    LIBS calibration_synthetic soi::sim_render soi::sim_frames soi::apriltag)
  target_compile_definitions(calibration_render_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()
