# planning: where to mount fiducials so every walkable viewpoint meets an error bound, with the
# cart's visibility prediction and the error model; the uniform placement to compare with.
soi_library(host_planning
  SOURCES planner.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::scene soi::camera soi::core
  PRIVATE_LIBS soi::errormodel soi::cart_tracking soi::calibration Threads::Threads)
add_library(soi::planning ALIAS soi_host_planning)

# A plan verified by a simulated capture: the simulator's ray tracer renders the planned scene,
# the cart's tracker detects and its estimator poses, the error model bounds. Apart from the
# planner so the planner needs no renderer.
if(TARGET soi::sim_render)
  soi_library(host_planning_verify
    SOURCES verify.cpp
    INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
    PUBLIC_LIBS soi::scene soi::camera soi::core
    PRIVATE_LIBS soi::planning soi::errormodel soi::cart_tracking soi::sim_render)
  add_library(soi::planning_verify ALIAS soi_host_planning_verify)
endif()
