# calibration: the observation model (frames, fiducials, corner observations from a dataset),
# intrinsic calibration of the catadioptric camera and bundle adjustment over poses and
# fiducials (Ceres). Depends on common only.
soi_library(host_calibration
  SOURCES problem.cpp intrinsics.cpp image_circle.cpp bundle.cpp report.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::report soi::scene soi::fiducial soi::camera soi::dataset soi::image soi::geometry soi::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS Ceres::ceres fmt::fmt)
add_library(soi::calibration ALIAS soi_host_calibration)
# GCC 12 at -O2 reports -Wnull-dereference inside nlohmann::json's inlined accessors (a false
# positive, as for the CLI programs); only the two files that read or write JSON opt out.
set_source_files_properties(problem.cpp report.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
