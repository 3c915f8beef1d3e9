# cart tracking: fiducial prediction and detection on rendered frames, pose from bearings, the
# live pose filter on a simulated drive; stability on degenerate geometry; the tracking bench.
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)
