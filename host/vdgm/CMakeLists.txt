# vdgm: object close-ups for AR (ar-vdgm-vdtm): view-dependent geometry modification (the rough
# model's depth map at the user's camera expanded and smoothed by the discrete Poisson equation,
# jump edges kept) and per-pixel view-dependent texture mapping over the cameras' spherical
# Delaunay triangulation, with the model-based and VDTM baselines.
soi_library(host_vdgm
  SOURCES depth_modification.cpp close_up.cpp capture_file.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::camera soi::image soi::scene soi::geometry soi::core
  PRIVATE_LIBS soi::raytrace soi::navspace Eigen3::Eigen soi::opencv nlohmann_json::nlohmann_json fmt::fmt)
add_library(soi::vdgm ALIAS soi_host_vdgm)
# GCC 12 at -O2 reports -Wnull-dereference inside Eigen's inlined sparse-matrix accessors (a false
# positive on a matrix that is always assembled before use), and inside nlohmann::json's.
set_source_files_properties(depth_modification.cpp capture_file.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
