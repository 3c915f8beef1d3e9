# Predictive prefetching (host/prefetch): the cut invariants, the bandwidth limiter, failures of
# reads and decodes, extreme viewers; Table 3 of vis2002 as a benchmark on the gallery scene.
soi_gtest(prefetch_unit_tests LABEL unit TIMEOUT 120
  SOURCES unit/prefetch_test.cpp
  LIBS soi::prefetch soi::navspace soi::dataset soi::core)
soi_gtest(prefetch_stability_tests LABEL stability TIMEOUT 120
  SOURCES stability/prefetch_stability_test.cpp
  LIBS soi::prefetch soi::navspace soi::dataset soi::core)
