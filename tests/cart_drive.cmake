# The cart's ZLAC8015D MotorDrive backend: options and conversions (pure), and the backend
# against the simulated drive over Modbus TCP on loopback and RTU on a pty (hil).
soi_gtest(cart_drive_unit_tests LABEL unit
  SOURCES unit/cart/cart_drive_options_test.cpp
  LIBS soi::cart_drive)
soi_gtest(cart_drive_stability_tests LABEL stability
  SOURCES stability/cart_drive_conversions_test.cpp
  LIBS soi::cart_drive)
if(SOI_PART_SIM)
  soi_gtest(cart_drive_hil_tests LABEL hil
    SOURCES hil/cart_drive_zlac8015d_test.cpp
    LIBS soi::cart_drive soi::sim_drive)
endif()
