soi_gtest(sim_devices_unit_tests LABEL unit
  SOURCES unit/hw_sim/sim_devices_test.cpp
  LIBS soi::sim_devices)
