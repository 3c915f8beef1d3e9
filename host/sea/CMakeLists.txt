# sea: the multiresolution compression tree of a sea of images (vis2002 section 5): the tree of
# half-edge collapses, reference and residual images predicted through the proxy warp
# (host/render), the container file and its decoder.
pkg_check_modules(LIBJXL REQUIRED IMPORTED_TARGET libjxl)
soi_library(host_sea
  SOURCES byte_source.cpp tree.cpp codec.cpp predictor.cpp predictors.cpp container.cpp sea.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::camera soi::image soi::scene soi::geometry soi::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS soi::render soi::navspace soi::dataset PkgConfig::LIBJXL Threads::Threads)
add_library(soi::sea ALIAS soi_host_sea)
set_source_files_properties(sea.cpp container.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
