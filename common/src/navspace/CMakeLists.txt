# navspace: Delaunay triangulations of the navigation spaces (plane, sphere, spacetime) with
# exact predicates. CGAL stays private: only these sources include it (each CGAL translation unit
# takes ~15 s to compile, so the three spaces are separate units that build in parallel).
soi_library(common_navspace
  SOURCES types.cpp delaunay2.cpp sphere.cpp delaunay3.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::geometry
  PRIVATE_LIBS CGAL::CGAL)
add_library(soi::navspace ALIAS soi_common_navspace)
# GCC 12 reports "potential null pointer dereference" inside CGAL's inlined Compact_container
# iterators (a middle-end warning that ignores SYSTEM headers); it is off for these units only.
set_source_files_properties(delaunay2.cpp sphere.cpp delaunay3.cpp
  PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
