soi_library(common_image
  SOURCES image.cpp jpeg.cpp png.cpp metrics.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::core soi::opencv
  PRIVATE_LIBS PkgConfig::TURBOJPEG PkgConfig::PNG)
add_library(soi::image ALIAS soi_common_image)
