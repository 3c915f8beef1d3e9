# render: novel-view reconstruction (vis2002 section 7): the proxy warp, image sources and the
# renderer that blends the three captured images around the viewer.
find_package(embree 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core)
soi_library(host_render
  SOURCES proxy_warp.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::camera soi::scene soi::image soi::geometry soi::core
  PRIVATE_LIBS embree Threads::Threads)
add_library(soi::render ALIAS soi_host_render)
