# motion: automated capture runs on common's zigzag planner (soi::coverage): the plan file, the
# path follower, run progress and the coverage map.
soi_library(cart_motion
  SOURCES plan_io.cpp path_follower.cpp run_progress.cpp coverage_map.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::coverage soi::scene soi::geometry soi::image soi::core soi::hal
  PRIVATE_LIBS nlohmann_json::nlohmann_json fmt::fmt)
