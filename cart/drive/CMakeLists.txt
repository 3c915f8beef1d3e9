# drive: the MotorDrive backend for a ZLAC8015D-class servo driver over libmodbus (RTU or TCP).
soi_library(cart_drive
  SOURCES conversions.cpp modbus_link.cpp zlac8015d_drive.cpp zlac8015d_options.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::hal soi::config soi::core
  PRIVATE_LIBS PkgConfig::LIBMODBUS)
