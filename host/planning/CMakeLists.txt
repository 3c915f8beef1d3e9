# planning: where to mount fiducials so every walkable viewpoint meets an error bound, with the
# cart's visibility prediction and the error model; the uniform placement to compare with. The
# controller (`soi plan-fiducials`) plans a scene, writes the planned scene, figures and report,
# and runs the check by a rendered capture it is given (host/eval has the check).
soi_library(host_planning
  SOURCES planner.cpp controller.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::scene soi::camera soi::fiducial soi::core
  PRIVATE_LIBS soi::errormodel soi::calibration soi::dataset soi::report yaml-cpp fmt::fmt
               nlohmann_json::nlohmann_json)
set_source_files_properties(controller.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
add_library(soi::planning ALIAS soi_host_planning)
