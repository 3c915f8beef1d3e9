# cart_devices: the cart's `sim` GpioLines and Gamepad backends over soi-sim's control socket
# (each device opens its own connection). Linked by soi-cartd; depends on the client library and
# the HAL interfaces only.
soi_library(hw_sim_cart_devices
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/sim_gpio_client.cpp ${CMAKE_CURRENT_LIST_DIR}/sim_gamepad_client.cpp
  INCLUDE ${SOI_HW_SIM_INCLUDE}
  PUBLIC_LIBS soi::sim_client soi::hal soi::config)
add_library(soi::sim_cart_devices ALIAS soi_hw_sim_cart_devices)
