# run: a capture run as the host stages open it (dataset, camera, live or bundle poses).
soi_library(common_run
  SOURCES run.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::dataset soi::camera soi::geometry soi::core nlohmann_json::nlohmann_json)
add_library(soi::run ALIAS soi_common_run)
# GCC 12 at -O2: -Wnull-dereference inside nlohmann-json's inlined code (see common/src/camera).
set_source_files_properties(run.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
