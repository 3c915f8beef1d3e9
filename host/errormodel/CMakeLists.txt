# errormodel: the per-image pose error bound (the region that may contain the centre of
# projection) from detection and fiducial bounds; the fiducial planner builds on it.
soi_library(host_errormodel
  SOURCES error_model.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::camera soi::core Eigen3::Eigen)
add_library(soi::errormodel ALIAS soi_host_errormodel)
