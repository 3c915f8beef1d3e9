soi_gtest(hal_unit_tests LABEL unit
  SOURCES unit/common/hal_device_test.cpp
  LIBS soi::hal)
