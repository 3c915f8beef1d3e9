# hal: the device interfaces (MotorDrive, GpioLines, CameraSource, Gamepad) and their lifecycle.
# The bottom of the device stack: the cart's backends (real and simulated) and the simulator's
# own devices implement these, so they depend on core and camera (a camera states its intrinsics
# as a camera spec) only (docs/architecture.md, Layers).
soi_library(common_hal
  SOURCES device.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::camera soi::core)
add_library(soi::hal ALIAS soi_common_hal)
