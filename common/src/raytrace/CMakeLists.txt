# raytrace: Embree 3 ray casting shared by the proxy warp (ProxyGeometry) and the simulator's
# ray-traced camera (owned devices and scenes, triangle meshes from the scene model).
soi_library(common_raytrace
  SOURCES embree.cpp proxy_geometry.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::scene soi::geometry soi::core embree)
add_library(soi::raytrace ALIAS soi_common_raytrace)
