# vdgm: view-dependent geometry modification (ar-vdgm-vdtm, Section 4): the rough model's depth
# map at the user's camera expanded and smoothed by the discrete Poisson equation, jump edges kept.
soi_library(host_vdgm
  SOURCES depth_modification.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::core
  PRIVATE_LIBS Eigen3::Eigen soi::opencv fmt::fmt)
add_library(soi::vdgm ALIAS soi_host_vdgm)
# GCC 12 at -O2 reports -Wnull-dereference inside Eigen's inlined sparse-matrix accessors (a false
# positive on a matrix that is always assembled before use).
set_source_files_properties(depth_modification.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
