soi_library(common_camera
  SOURCES camera_model.cpp reprojection.cpp camera_spec_yaml.cpp camera_spec_json.cpp ray_remap.cpp
          camera_compare.cpp
          panorama.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::geometry soi::image soi::config Eigen3::Eigen soi::opencv
              nlohmann_json::nlohmann_json
  PRIVATE_LIBS fmt::fmt)
add_library(soi::camera ALIAS soi_common_camera)
# GCC 12 at -O2 reports -Wnull-dereference inside nlohmann-json's inlined conversions (a false
# positive in a SYSTEM header that the warning ignores the SYSTEM marking of).
set_source_files_properties(camera_spec_json.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
