# cart: the daemon on the capture cart (docs/architecture.md). It must not depend on host.
# Each component is one soi_library with an explicit link list.
set(SOI_CART_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The device interfaces the backends implement are common's hal (soi::hal).

# Components, each in its own folder with its own CMakeLists.txt (dependency order): the device
# backends, then tracking, motion, safety, the capture pipeline, the control API and the browser
# console on it, and the daemon that joins them.
# SOI_CART_COMPONENTS narrows the build to some of them while working on them (empty = all).
set(SOI_CART_COMPONENTS "" CACHE STRING "cart components to build (empty = all)")
set(soi_cart_all backends drive gpio camera gamepad tracking motion safety capture api console daemon)
set(soi_cart_components ${SOI_CART_COMPONENTS})
if(NOT soi_cart_components)
  set(soi_cart_components ${soi_cart_all})
endif()
foreach(component IN LISTS soi_cart_components)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
