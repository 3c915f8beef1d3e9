soi_gtest(sim_world_unit_tests LABEL unit
  SOURCES unit/sim_world_test.cpp
  LIBS soi::sim_world)
