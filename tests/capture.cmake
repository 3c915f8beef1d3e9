# cart capture: the capture pipeline (camera -> tracker stage and JPEG pool -> dataset).
soi_gtest(capture_unit_tests LABEL unit
  SOURCES unit/capture_pipeline_test.cpp
  LIBS soi::cart_capture soi::dataset soi::image soi::config)
