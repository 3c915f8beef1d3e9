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
# backends, then tracking, motion, safety, the capture pipeline, the control API and the browser
# console on it, and the daemon that joins them.
# SOI_CART_COMPONENTS narrows the build to some of them while working on them (empty = all).
set(SOI_CART_COMPONENTS "" CACHE STRING "cart components to build (empty = all)")
set(soi_cart_all drive gpio camera gamepad tracking motion safety capture api console daemon)
set(soi_cart_components ${SOI_CART_COMPONENTS})
if(NOT soi_cart_components)
  set(soi_cart_components ${soi_cart_all})
endif()
foreach(component IN LISTS soi_cart_components)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
