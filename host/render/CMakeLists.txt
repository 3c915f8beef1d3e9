# render: novel-view reconstruction (vis2002 section 7, cga2003 Figure 7): the proxy and feature
# warps, image sources and the renderer that blends the three captured images around the viewer.
soi_library(host_render
  SOURCES proxy_warp.cpp feature_warp.cpp blend_kernel.cpp project_kernel.cpp renderer.cpp views.cpp image_source.cpp path_file.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::features soi::raytrace soi::camera soi::scene soi::image soi::navspace soi::dataset
              soi::geometry soi::core Threads::Threads
  PRIVATE_LIBS soi::run yaml-cpp)
add_library(soi::render ALIAS soi_host_render)
# The fused sampling computes interpolated coordinates as FillBand does (a multiply, then an
# add): no contraction into FMA, so the AVX2 and portable paths give the same bytes.
set_source_files_properties(blend_kernel.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
