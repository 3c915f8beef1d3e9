soi_gtest(sim_devices_unit_tests LABEL unit
  SOURCES unit/sim_devices_test.cpp
  LIBS soi::sim_devices)
