# hw_sim frames: soi-sim's camera frame stream and the cart's `sim` camera backend.
soi_gtest(sim_frames_process_tests LABEL hil
  SOURCES hil/sim_frames_stream_test.cpp
  LIBS soi::cart_sim soi::sim_client PkgConfig::LIBMODBUS)
target_compile_definitions(sim_frames_process_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>")
add_dependencies(sim_frames_process_tests soi-sim)
soi_gtest(sim_frames_unit_tests LABEL unit
  SOURCES unit/hw_sim/sim_frames_camera_assembly_test.cpp
  LIBS soi::sim_frames)
