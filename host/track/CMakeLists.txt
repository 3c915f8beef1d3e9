# track: offline re-detection of the fiducials of a capture dataset at full quality with the
# cart's AprilTag wrapper, merged with the live detections; the detections file the calibration
# commands read. Host may link cart libraries (never the reverse).
# The detections file's reader alone (soi::track_file): what `soi bundle` and the fuzzer need.
soi_library(host_track_file
  SOURCES detections_file.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::dataset soi::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS fmt::fmt)
add_library(soi::track_file ALIAS soi_host_track_file)
soi_library(host_track
  SOURCES offline_tracker.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::track_file soi::fiducial soi::dataset soi::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS soi::calibration soi::report soi::camera soi::image soi::scene fmt::fmt
               Threads::Threads)
add_library(soi::track ALIAS soi_host_track)
# GCC 12 at -O2 reports -Wnull-dereference inside nlohmann::json's inlined accessors (a false
# positive, as in calibration).
set_source_files_properties(offline_tracker.cpp detections_file.cpp PROPERTIES COMPILE_OPTIONS
                            -Wno-null-dereference)
