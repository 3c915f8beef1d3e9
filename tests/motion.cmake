# cart motion: zigzag coverage planner, path follower, run progress, coverage map.
# The unit tests drive the simulator's cart physics (not in a cart build).
if(SOI_PART_SIM)
  soi_gtest(motion_unit_tests LABEL unit
    SOURCES unit/cart/motion_planner_test.cpp unit/cart/motion_run_test.cpp
    LIBS soi::cart_motion soi::sim_physics soi::image)
  # The office run's coverage map is also written here for people to look at.
  target_compile_definitions(motion_unit_tests PRIVATE SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes"
                             SOI_MOTION_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts/motion")
endif()
soi_gtest(motion_stability_tests LABEL stability
  SOURCES stability/motion_stability_test.cpp
  LIBS soi::cart_motion)
