# cart gpio: the debouncer, the gpiod backend's options and (with libgpiod) its error paths.
soi_gtest(cart_gpio_unit_tests LABEL unit
  SOURCES unit/cart/cart_gpio_debouncer_test.cpp unit/cart/cart_gpio_options_test.cpp
  LIBS soi::cart_gpio)
if(SOI_WITH_GPIOD)
  soi_gtest(cart_gpio_gpiod_tests LABEL unit
    SOURCES unit/cart/cart_gpio_gpiod_test.cpp
    LIBS soi::cart_gpio)
else()
  set_property(TARGET cart_gpio_unit_tests APPEND PROPERTY COMPILE_DEFINITIONS SOI_NO_GPIOD=1)
endif()
