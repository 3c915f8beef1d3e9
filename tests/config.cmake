soi_gtest(config_unit_tests LABEL unit
  SOURCES unit/common/config_yaml_test.cpp
  LIBS soi::config)
