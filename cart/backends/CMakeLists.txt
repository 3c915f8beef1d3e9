# backends: device backends that are not a component of their own. sim: the cart's `sim`
# CameraSource, GpioLines and Gamepad, which speak soi-sim's control socket through proto's
# sim_link (the device side of the protocol) and link nothing of the simulator itself.
soi_library(cart_sim
  SOURCES sim/sim_camera_source.cpp sim/sim_gpio_client.cpp sim/sim_gamepad_client.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::sim_link soi::hal soi::config soi::core)
