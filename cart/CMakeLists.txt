# cart: the daemon on the capture cart (DESIGN.md sections 5-7). It must not depend on host.
# Each component is one soi_library with an explicit link list.
set(SOI_CART_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# hal: the device interfaces (MotorDrive, GpioLines, CameraSource, Gamepad) and their lifecycle.
# The simulator implements them too, so this component depends on common only.
soi_library(cart_hal
  SOURCES hal/device.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::core)
add_library(soi::hal ALIAS soi_cart_hal)

# Components, each in its own folder with its own CMakeLists.txt (dependency order): the device
# backends, then tracking, motion, safety, the capture pipeline, and the daemon that joins them.
foreach(component drive gpio camera gamepad tracking motion safety capture daemon)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
