soi_gtest(sim_drive_unit_tests LABEL unit
  SOURCES unit/hw_sim/sim_drive_model_test.cpp
  LIBS soi::sim_drive)
# The drive over real wires: libmodbus as a client over TCP and the pty, and mbpoll (a
# third-party Modbus master) as a peer.
soi_gtest(sim_drive_wire_tests LABEL hil
  SOURCES hil/sim_drive_wire_test.cpp
  LIBS soi::sim_drive PkgConfig::LIBMODBUS)
