# Exports of a capture run (host/export): nerfstudio and COLMAP, with their readers.
soi_gtest(export_unit_tests LABEL unit
  SOURCES unit/host/export_test.cpp
  LIBS soi::export soi::dataset soi::camera soi::image)
