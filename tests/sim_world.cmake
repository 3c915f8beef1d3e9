soi_gtest(sim_world_unit_tests LABEL unit
  SOURCES unit/hw_sim/sim_world_test.cpp unit/hw_sim/sim_world_script_test.cpp
          unit/hw_sim/sim_world_survey_test.cpp
  LIBS soi::sim_world)
# soi-sim as a process: libmodbus over the pty and TCP, the control socket, faults, signals.
soi_gtest(sim_world_process_tests LABEL hil
  SOURCES hil/sim_world_process_test.cpp
  LIBS soi::sim_client PkgConfig::LIBMODBUS)
target_compile_definitions(sim_world_process_tests PRIVATE SOI_SIM_EXE="$<TARGET_FILE:soi-sim>"
                                                           SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")
add_dependencies(sim_world_process_tests soi-sim)
soi_fuzzer(sim_control_request_fuzzer
  SOURCES fuzz/sim_control_request_fuzzer.cpp
  LIBS soi::sim_control
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/sim_control_request_fuzzer)
soi_fuzzer(sim_motion_script_fuzzer
  SOURCES fuzz/sim_motion_script_fuzzer.cpp
  LIBS soi::sim_world
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/sim_motion_script_fuzzer)
# soi-sim-capture as a process: its live pose is the cart's own fix, the truth only as an oracle.
soi_gtest(sim_capture_process_tests LABEL hil
  SOURCES hil/sim_capture_test.cpp
  LIBS soi::dataset)
target_compile_definitions(sim_capture_process_tests
                           PRIVATE SOI_SIM_CAPTURE="$<TARGET_FILE:soi-sim-capture>")
add_dependencies(sim_capture_process_tests soi-sim-capture)
if(TARGET soi)  # `soi compress` on the capture, where the host is built
  target_compile_definitions(sim_capture_process_tests PRIVATE SOI_CLI="$<TARGET_FILE:soi>")
  add_dependencies(sim_capture_process_tests soi)
endif()
