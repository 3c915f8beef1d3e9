# cart tracking: fiducial prediction and detection on rendered frames, pose from bearings, the
# live pose filter on a simulated drive; stability on degenerate geometry; the tracking bench.
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)

# The surveyed map's reader and writer (cart builds too).
soi_gtest(fiducial_unit_tests LABEL unit
  SOURCES unit/common/fiducial_survey_test.cpp
  LIBS soi::fiducial)

# The unit tests detect fiducials on frames the simulator's renderer draws (not in a cart build).
if(SOI_PART_SIM)
  soi_gtest(tracking_unit_tests LABEL unit
    SOURCES unit/common/fiducial_tracker_test.cpp unit/common/pose_from_corners_test.cpp
            unit/cart/tracking_pose_test.cpp
    LIBS soi::cart_tracking soi::fiducial soi::track soi::sim_render soi::sim_physics soi::scene
         soi::camera)
  target_compile_definitions(tracking_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()

soi_gtest(tracking_stability_tests LABEL stability
  SOURCES stability/tracking_stability_test.cpp
  LIBS soi::cart_tracking soi::fiducial soi::scene soi::camera)

if(SOI_PART_SIM)
  soi_benchmark(tracking_bench
    SOURCES bench/tracking_bench.cpp
    LIBS soi::cart_tracking soi::fiducial soi::track soi::sim_render soi::sim_physics soi::scene
         soi::camera)
endif()
if(TARGET tracking_bench)
  target_compile_definitions(tracking_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()
# The smallest tag the live and offline trackers find, by footprint, on the corridor walk.
if(SOI_PART_SIM)
  soi_benchmark(detection_limit_bench
    SOURCES bench/detection_limit_bench.cpp
    LIBS soi::fiducial soi::track soi::report soi::sim_render soi::scene soi::camera)
endif()
if(TARGET detection_limit_bench)
  target_compile_definitions(detection_limit_bench PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
endif()

soi_fuzzer(fiducial_survey_fuzzer
  SOURCES fuzz/fiducial_survey_fuzzer.cpp
  LIBS soi::fiducial
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/fiducial_survey_fuzzer)
