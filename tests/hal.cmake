soi_gtest(hal_unit_tests LABEL unit
  SOURCES unit/hal_device_test.cpp
  LIBS soi::hal)
