# errormodel: the per-image pose error bound (the region that may contain the centre of
# projection) from detection and fiducial bounds; the fiducial planner builds on it. The
# controller (`soi error-model`) bounds every frame of a run and writes its files and report.
soi_library(host_errormodel
  SOURCES error_model.cpp controller.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::camera soi::core Eigen3::Eigen
  PRIVATE_LIBS soi::calibration soi::run soi::dataset soi::report fmt::fmt
               nlohmann_json::nlohmann_json)
set_source_files_properties(controller.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
add_library(soi::errormodel ALIAS soi_host_errormodel)
