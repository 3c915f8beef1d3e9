soi_gtest(geometry_unit_tests LABEL unit
  SOURCES unit/common/geometry_transform_test.cpp
  LIBS soi::geometry)
soi_gtest(geometry_stability_tests LABEL stability
  SOURCES stability/geometry_transform_stability_test.cpp
  LIBS soi::geometry)
