# capture: camera -> bounded queues -> tracker stage and JPEG encoder pool -> dataset writer.
soi_library(cart_capture
  SOURCES options.cpp pipeline.cpp preview.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::hal soi::core soi::image soi::camera soi::dataset soi::config
  PRIVATE_LIBS soi::opencv)
