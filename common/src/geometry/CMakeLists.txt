soi_library(common_geometry
  SOURCES transform.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::core Eigen3::Eigen)
add_library(soi::geometry ALIAS soi_common_geometry)
