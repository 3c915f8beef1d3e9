soi_gtest(core_unit_tests LABEL unit
  SOURCES unit/core_status_test.cpp
  LIBS soi::core)
