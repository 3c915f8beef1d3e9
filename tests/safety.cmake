# cart safety: the safety supervisor (docs/safety.md), in simulated time.
soi_gtest(safety_unit_tests LABEL unit
  SOURCES unit/cart/safety_supervisor_test.cpp
  LIBS soi::cart_safety)
