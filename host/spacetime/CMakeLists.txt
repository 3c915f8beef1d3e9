# spacetime: free-viewpoint and free-time video from unsynchronised cameras (spacetime
# tetrahedra, docs/spacetime.md): time offsets from audio, the navigation space, correspondence
# fields (OpenCV DIS), colour correction, rendering and trajectories.
soi_library(host_spacetime
  SOURCES rig.cpp sync.cpp navigation.cpp correspondence.cpp colour.cpp render.cpp capture.cpp
    trajectory.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::navspace soi::media soi::image soi::geometry soi::core soi::opencv soi::opencv_video
  PRIVATE_LIBS nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
add_library(soi::spacetime ALIAS soi_host_spacetime)
set_source_files_properties(rig.cpp trajectory.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
