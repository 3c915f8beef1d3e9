# features: feature globalization (cga2003 "Image warping", I3D 2003): KLT tracks propagated over
# the capture plane, greedily labelled into global features, triangulated; and their file.
soi_library(host_features
  SOURCES globalize.cpp features_file.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::camera soi::image soi::navspace soi::geometry soi::core
  PRIVATE_LIBS soi::dataset soi::report soi::opencv_video)
add_library(soi::features ALIAS soi_host_features)
