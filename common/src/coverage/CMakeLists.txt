# coverage: the walkable region (polygons with holes: containment, clearance, shortest paths,
# shrinking by a margin) and the boustrophedon zigzag planner over it. Shared by the cart's
# automated runs and the simulator's direct captures, so both walk the same rows.
# CGAL stays private to region_offset.cpp, the only unit that includes it.
soi_library(common_coverage
  SOURCES region.cpp region_offset.cpp zigzag_planner.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::scene soi::geometry soi::core
  PRIVATE_LIBS CGAL::CGAL)
add_library(soi::coverage ALIAS soi_common_coverage)
# GCC 12's middle-end "potential null pointer dereference" inside CGAL's inlined containers
# ignores SYSTEM headers, and for aarch64 so does its "may be used uninitialized" inside CGAL's
# Epic_converter (a std::pair built from a default Line_2); off for the CGAL unit only.
set_source_files_properties(region_offset.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wno-null-dereference;-Wno-maybe-uninitialized")
