soi_library(common_camera
  SOURCES camera_model.cpp reprojection.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::geometry Eigen3::Eigen soi::opencv)
add_library(soi::camera ALIAS soi_common_camera)
