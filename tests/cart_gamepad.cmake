# cart gamepad: the Xbox 360 report parser and mapping, the libusb backend's options and (with
# libusb) its no-pad paths, and a fuzz harness for the parser.
soi_gtest(cart_gamepad_unit_tests LABEL unit
  SOURCES unit/cart/cart_gamepad_report_test.cpp unit/cart/cart_gamepad_usb_test.cpp
  LIBS soi::cart_gamepad)
if(NOT SOI_WITH_LIBUSB)
  # Without the backend only the parser and options tests apply.
  set_property(TARGET cart_gamepad_unit_tests APPEND PROPERTY COMPILE_DEFINITIONS SOI_NO_LIBUSB=1)
endif()
soi_fuzzer(cart_gamepad_report_fuzzer
  SOURCES fuzz/cart_gamepad_report_fuzzer.cpp
  LIBS soi::cart_gamepad
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/cart_gamepad_report_fuzzer)
