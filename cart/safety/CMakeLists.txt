# safety: the safety supervisor (DESIGN.md section 6), pure logic on an injected clock.
soi_library(cart_safety
  SOURCES supervisor.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::hal soi::core)
