# eval: evaluation against the simulator's truth, for the host's scoring commands. The only host
# library allowed to link the simulator, and only through its truth renderer (soi::sim_truth);
# no production host library links this one (docs/architecture.md, Truth).
#   plan_verify  a fiducial plan checked by a simulated capture (rendered frames, the tracker,
#                the pose estimate, the error bound against the true error)
#   close_up_score  an AR close-up against the ideal AR image and the true silhouette
#   spacetime_score  a spacetime capture's offsets, colours and novel (view, time) images
soi_library(host_eval
  SOURCES plan_verify.cpp close_up_score.cpp spacetime_score.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::spacetime soi::scene soi::camera soi::image soi::core
  PRIVATE_LIBS soi::planning soi::errormodel soi::fiducial soi::sim_truth soi::opencv fmt::fmt)
add_library(soi::eval ALIAS soi_host_eval)
set_source_files_properties(spacetime_score.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
