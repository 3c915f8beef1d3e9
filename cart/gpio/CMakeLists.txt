# gpio: the cart's e-stop, bumpers and output lines. The debouncer and the options are pure and
# always built (alias soi::cart_gpio from soi_library); the libgpiod 1.6 backend only with SOI_WITH_GPIOD (cmake/SoiHardware.cmake).
set(soi_gpio_sources debouncer.cpp gpiod_options.cpp)
if(SOI_WITH_GPIOD)
  list(APPEND soi_gpio_sources gpiod_lines.cpp)
else()
  list(APPEND soi_gpio_sources gpiod_unavailable.cpp)
endif()
soi_library(cart_gpio
  SOURCES ${soi_gpio_sources}
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::hal soi::config soi::core)
if(SOI_WITH_GPIOD)
  target_link_libraries(soi_cart_gpio PRIVATE PkgConfig::LIBGPIOD)
endif()
