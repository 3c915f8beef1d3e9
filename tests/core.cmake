soi_gtest(core_unit_tests LABEL unit
  SOURCES unit/common/core_status_test.cpp
  LIBS soi::core)
soi_gtest(core_services_unit_tests LABEL unit
  SOURCES unit/common/core_clock_test.cpp unit/common/core_progress_test.cpp unit/common/core_log_test.cpp
  LIBS soi::core)
