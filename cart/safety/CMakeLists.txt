# safety: the safety supervisor (docs/architecture.md, "Safety on the cart"), pure logic on an injected clock.
soi_library(cart_safety
  SOURCES supervisor.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::hal soi::core)
