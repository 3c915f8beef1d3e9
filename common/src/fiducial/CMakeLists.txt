# fiducial: the geometry and detection of AprilTag fiducials that the cart (live tracking) and
# the host (offline tracking, fiducial planning) share: the surveyed map, visibility prediction,
# the rectified-patch detector (and its full-frame mode), and the pose from bearings.
soi_library(common_fiducial
  SOURCES fiducial_map.cpp survey.cpp visibility.cpp patch_rectifier.cpp fiducial_tracker.cpp
          pose_from_bearings.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::camera soi::scene soi::config soi::image soi::geometry soi::dataset soi::core
  PRIVATE_LIBS soi::apriltag soi::ceres_headers)
add_library(soi::fiducial ALIAS soi_common_fiducial)
