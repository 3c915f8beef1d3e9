soi_gtest(core_unit_tests LABEL unit
  SOURCES unit/core_status_test.cpp
  LIBS soi::core)
soi_gtest(core_services_unit_tests LABEL unit
  SOURCES unit/core_clock_test.cpp unit/core_progress_test.cpp unit/core_log_test.cpp
  LIBS soi::core)
