# gamepad: the Xbox 360 class pad. The report parser and the options are pure and always built
# (alias soi::cart_gamepad from soi_library); the libusb backend only with SOI_WITH_LIBUSB.
set(soi_gamepad_sources xbox360_report.cpp usb_options.cpp)
if(SOI_WITH_LIBUSB)
  list(APPEND soi_gamepad_sources usb_gamepad.cpp)
else()
  list(APPEND soi_gamepad_sources usb_unavailable.cpp)
endif()
soi_library(cart_gamepad
  SOURCES ${soi_gamepad_sources}
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::hal soi::config soi::core)
if(SOI_WITH_LIBUSB)
  target_link_libraries(soi_cart_gamepad PRIVATE PkgConfig::LIBUSB)
endif()
