# motion: automated capture runs (zigzag coverage plan, path follower, run progress, coverage
# map). CGAL stays private to region_offset.cpp, the only unit that includes it.
soi_library(cart_motion
  SOURCES region.cpp region_offset.cpp zigzag_planner.cpp plan_io.cpp atomic_file.cpp
          path_follower.cpp run_progress.cpp coverage_map.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::scene soi::geometry soi::image soi::core soi::hal
  PRIVATE_LIBS CGAL::CGAL nlohmann_json::nlohmann_json fmt::fmt)
# GCC 12's middle-end "potential null pointer dereference" inside CGAL's inlined containers
# ignores SYSTEM headers; off for the CGAL unit only.
set_source_files_properties(region_offset.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
