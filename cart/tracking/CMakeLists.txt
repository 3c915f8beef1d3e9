# tracking: the live pose filter (odometry + bearings) on common's fiducial geometry and
# detector (soi::fiducial). Depends on common only (and the header-only jets of Ceres); never on
# hw_sim.
soi_library(cart_tracking
  SOURCES pose_filter.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::fiducial soi::camera soi::geometry soi::core
  PRIVATE_LIBS soi::ceres_headers)
