# eval: evaluation against the simulator's truth, for the host's scoring commands. The only host
# library allowed to link the simulator, and only through its truth renderer (soi::sim_truth);
# no production host library links this one (docs/architecture.md, Truth).
#   plan_verify  a fiducial plan checked by a simulated capture (rendered frames, the tracker,
#                the pose estimate, the error bound against the true error)
soi_library(host_eval
  SOURCES plan_verify.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::scene soi::camera soi::core
  PRIVATE_LIBS soi::planning soi::errormodel soi::fiducial soi::sim_truth)
add_library(soi::eval ALIAS soi_host_eval)
