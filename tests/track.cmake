# host offline tracking: full-quality re-detection of a rendered dataset, the merge with the live
# detections, the detections file and its fuzzer.
set(SOI_SCENES_DIR ${CMAKE_SOURCE_DIR}/scenes)

if(TARGET soi::sim_render AND TARGET calibration_synthetic)
  soi_gtest(track_unit_tests LABEL unit TIMEOUT 300
    SOURCES unit/host/track_offline_test.cpp unit/host/track_peer_data_test.cpp
    LIBS soi::track calibration_synthetic soi::sim_render soi::cart_tracking soi::fiducial soi::dataset soi::image)
  target_compile_definitions(track_unit_tests PRIVATE SOI_SCENES_DIR="${SOI_SCENES_DIR}")
  target_compile_options(track_unit_tests PRIVATE -Wno-null-dereference)
endif()

soi_fuzzer(track_detections_fuzzer
  SOURCES fuzz/track_detections_fuzzer.cpp
  LIBS soi::track_file
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/track_detections_fuzzer)

