# export: a capture run as input for other tools: nerfstudio (equirectangular frames and
# transforms.json) and COLMAP (a text model of pinhole cube faces). Depends on common only.
soi_library(host_export
  SOURCES export.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::run soi::camera soi::dataset soi::geometry soi::image soi::core
  PRIVATE_LIBS nlohmann_json::nlohmann_json Threads::Threads)
add_library(soi::export ALIAS soi_host_export)
# GCC 12 at -O2 reports -Wnull-dereference inside nlohmann::json's inlined accessors (a false
# positive, as in calibration).
set_source_files_properties(export.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
