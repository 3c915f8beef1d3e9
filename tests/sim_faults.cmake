soi_gtest(sim_faults_unit_tests LABEL unit
  SOURCES unit/hw_sim/sim_fault_command_test.cpp
  LIBS soi::sim_faults)
soi_fuzzer(sim_fault_command_fuzzer
  SOURCES fuzz/sim_fault_command_fuzzer.cpp
  LIBS soi::sim_faults
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/sim_fault_command_fuzzer)
