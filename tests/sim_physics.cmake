soi_gtest(sim_physics_unit_tests LABEL unit
  SOURCES unit/hw_sim/sim_physics_test.cpp
  LIBS soi::sim_physics soi::sim_drive)
