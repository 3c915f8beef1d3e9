# planning: where to mount fiducials so every walkable viewpoint meets an error bound, with the
# cart's visibility prediction and the error model; the uniform placement to compare with.
soi_library(host_planning
  SOURCES planner.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::scene soi::camera soi::core
  PRIVATE_LIBS soi::errormodel soi::fiducial soi::calibration soi::report)
add_library(soi::planning ALIAS soi_host_planning)
