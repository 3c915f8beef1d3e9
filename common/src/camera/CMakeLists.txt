soi_library(common_camera
  SOURCES camera_model.cpp reprojection.cpp camera_spec_yaml.cpp ray_remap.cpp panorama.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::geometry soi::image soi::config Eigen3::Eigen soi::opencv)
add_library(soi::camera ALIAS soi_common_camera)
