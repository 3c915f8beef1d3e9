# tracking: fiducial prediction, rectified-patch AprilTag detection, pose from bearings and the
# live pose filter (odometry + bearings). Depends on common only (and libapriltag, Ceres' tiny
# solver); never on hw_sim.
soi_library(cart_tracking
  SOURCES fiducial_map.cpp visibility.cpp patch_rectifier.cpp fiducial_tracker.cpp
          pose_from_bearings.cpp pose_filter.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::camera soi::scene soi::image soi::geometry soi::dataset soi::core
  PRIVATE_LIBS PkgConfig::APRILTAG Ceres::ceres)
