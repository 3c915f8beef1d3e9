// Spins the simulated cart in place (both motors +40 rpm in velocity mode, no ramps) over the
// simulator's Modbus TCP drive, so camera frames differ over time. gtest assertions: call it
// from a test body.
#pragma once

#include <gtest/gtest.h>
#include <modbus/modbus.h>

#include <cerrno>
#include <cstdint>

namespace soi::sim::hil {

inline void SpinInPlace(int port) {
  modbus_t* m = modbus_new_tcp("127.0.0.1", port);
  ASSERT_NE(m, nullptr);
  modbus_set_slave(m, 1);
  ASSERT_EQ(modbus_connect(m), 0) << modbus_strerror(errno);
  EXPECT_EQ(modbus_write_register(m, 0x200D, 3), 1);  // velocity mode
  const std::uint16_t ramps[4] = {0, 0, 0, 0};
  EXPECT_EQ(modbus_write_registers(m, 0x2080, 4, ramps), 4);
  EXPECT_EQ(modbus_write_register(m, 0x200E, 0x08), 1);  // enable
  const std::uint16_t v[2] = {40, 40};
  EXPECT_EQ(modbus_write_registers(m, 0x2088, 2, v), 2);
  modbus_close(m);
  modbus_free(m);
}

}  // namespace soi::sim::hil
