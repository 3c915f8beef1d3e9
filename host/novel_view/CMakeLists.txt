# novel_view: the controller of `soi render` (novel views along a path, from a container through
# the prefetcher's cut or a capture dataset, with frames.json and a page). Above render and
# prefetch; the true images it scores against are passed in, so it links no simulator.
soi_library(host_novel_view
  SOURCES controller.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::scene soi::camera soi::image soi::geometry soi::core
  PRIVATE_LIBS soi::prefetch soi::serve soi::render soi::features soi::navspace soi::report yaml-cpp
               nlohmann_json::nlohmann_json)
add_library(soi::novel_view ALIAS soi_host_novel_view)
