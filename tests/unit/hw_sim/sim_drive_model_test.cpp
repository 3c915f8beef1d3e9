// The simulated ZLAC8015D's register map and dynamics, driven in simulator time (no sleeps).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "soi/hw_sim/zlac8015d.hpp"

namespace soi::sim {
namespace {

using namespace zlac;
constexpr int64_t kMs = 1'000'000;

uint16_t Read(Zlac8015d& d, int64_t t, uint16_t a) {
  uint16_t v = 0xDEAD;
  EXPECT_EQ(d.ReadHolding(t, a, std::span<uint16_t>(&v, 1)), ModbusException::kNone)
      << std::hex << a;
  return v;
}

void Enable(Zlac8015d& d, int64_t t) {
  ASSERT_EQ(d.WriteSingle(t, kOperatingMode, 3), ModbusException::kNone);
  ASSERT_EQ(d.WriteSingle(t, kControlWord, kCmdEnable), ModbusException::kNone);
}

void SetSpeeds(Zlac8015d& d, int64_t t, int16_t l, int16_t r) {
  const uint16_t v[2] = {static_cast<uint16_t>(l), static_cast<uint16_t>(r)};
  ASSERT_EQ(d.WriteMultiple(t, kTargetSpeedLeft, v), ModbusException::kNone);
}

TEST(Zlac8015d, EveryDocumentedRegisterReads) {
  Zlac8015d d;
  const std::vector<uint16_t> regs = {
      kCommOfflineMs,  kClearPosition,    kOperatingMode,   kControlWord,     kAccelTimeLeft,
      kAccelTimeRight, kDecelTimeLeft,    kDecelTimeRight,  kTargetSpeedLeft, kTargetSpeedRight,
      kBusVoltage,     kMotorTemperature, kFaultLeft,       kFaultRight,      kEncoderLeftHigh,
      kEncoderLeftLow, kEncoderRightHigh, kEncoderRightLow, kActualSpeedLeft, kActualSpeedRight,
      kCurrentLeft,    kCurrentRight};
  for (uint16_t a : regs) Read(d, 0, a);
  EXPECT_EQ(Read(d, 0, kCommOfflineMs), 0);  // factory default: watchdog off
  EXPECT_NEAR(Read(d, 0, kBusVoltage) / 100.0, 25.2, 0.05);
}

TEST(Zlac8015d, WritableRegistersReadBack) {
  Zlac8015d d;
  EXPECT_EQ(d.WriteSingle(0, kCommOfflineMs, 500), ModbusException::kNone);
  EXPECT_EQ(Read(d, 0, kCommOfflineMs), 500);
  for (uint16_t a : {kAccelTimeLeft, kAccelTimeRight, kDecelTimeLeft, kDecelTimeRight}) {
    EXPECT_EQ(d.WriteSingle(0, a, 1234), ModbusException::kNone);
    EXPECT_EQ(Read(d, 0, a), 1234);
  }
  SetSpeeds(d, 0, -150, 150);
  EXPECT_EQ(static_cast<int16_t>(Read(d, 0, kTargetSpeedLeft)), -150);
  EXPECT_EQ(static_cast<int16_t>(Read(d, 0, kTargetSpeedRight)), 150);
}

TEST(Zlac8015d, IllegalAddressAnswers02) {
  Zlac8015d d;
  uint16_t v[4];
  for (uint16_t a : {uint16_t{0x0000}, uint16_t{0x2001}, uint16_t{0x20AF}, uint16_t{0xFFFF}}) {
    EXPECT_EQ(d.ReadHolding(0, a, std::span<uint16_t>(v, 1)), ModbusException::kIllegalDataAddress)
        << std::hex << a;
  }
  // A block that runs past the end of the map.
  EXPECT_EQ(d.ReadHolding(0, kCurrentLeft, std::span<uint16_t>(v, 4)),
            ModbusException::kIllegalDataAddress);
  // Read-only registers cannot be written.
  EXPECT_EQ(d.WriteSingle(0, kBusVoltage, 1), ModbusException::kIllegalDataAddress);
  EXPECT_EQ(d.WriteSingle(0, kEncoderLeftHigh, 0), ModbusException::kIllegalDataAddress);
}

TEST(Zlac8015d, BadValueAnswers03AndChangesNothing) {
  Zlac8015d d;
  EXPECT_EQ(d.WriteSingle(0, kOperatingMode, 9), ModbusException::kIllegalDataValue);
  EXPECT_EQ(d.WriteSingle(0, kControlWord, 0x42), ModbusException::kIllegalDataValue);
  EXPECT_EQ(d.WriteSingle(0, kAccelTimeLeft, 40000), ModbusException::kIllegalDataValue);
  EXPECT_EQ(d.WriteSingle(0, kTargetSpeedLeft, static_cast<uint16_t>(int16_t{-3001})),
            ModbusException::kIllegalDataValue);
  // FC16 is all or nothing: a bad second value leaves the first unchanged.
  const uint16_t v[2] = {100, static_cast<uint16_t>(int16_t{5000})};
  EXPECT_EQ(d.WriteMultiple(0, kTargetSpeedLeft, v), ModbusException::kIllegalDataValue);
  EXPECT_EQ(Read(d, 0, kTargetSpeedLeft), 0);
}

TEST(Zlac8015d, AccelerationRampThenSteadySpeed) {
  Zlac8015d d;
  d.Advance(0);
  ASSERT_EQ(d.WriteSingle(0, kAccelTimeLeft, 500), ModbusException::kNone);  // 1000 rpm in 500 ms
  ASSERT_EQ(d.WriteSingle(0, kAccelTimeRight, 1000), ModbusException::kNone);
  Enable(d, 0);
  SetSpeeds(d, 0, 100, -100);
  d.Advance(25 * kMs);  // halfway up the left ramp (100 rpm takes 50 ms)
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 50.0, 1e-6);
  EXPECT_NEAR(d.output(Wheel::kRight).speed_rpm, -25.0, 1e-6);
  d.Advance(200 * kMs);
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 100.0, 1e-9);
  EXPECT_NEAR(d.output(Wheel::kRight).speed_rpm, -100.0, 1e-9);
  EXPECT_EQ(static_cast<int16_t>(Read(d, 200 * kMs, kActualSpeedLeft)), 1000);  // 0.1 rpm units
}

TEST(Zlac8015d, EncoderCountsIntegrateSpeed) {
  DriveParams p;
  p.counts_per_revolution = 4096;
  Zlac8015d d(p);
  d.Advance(0);
  ASSERT_EQ(d.WriteSingle(0, kAccelTimeLeft, 0), ModbusException::kNone);  // instant
  ASSERT_EQ(d.WriteSingle(0, kAccelTimeRight, 0), ModbusException::kNone);
  Enable(d, 0);
  SetSpeeds(d, 0, 60, -30);  // 1 rev/s and -0.5 rev/s
  d.Advance(2000 * kMs);
  uint16_t v[4];
  ASSERT_EQ(d.ReadHolding(2000 * kMs, kEncoderLeftHigh, v), ModbusException::kNone);
  const auto left = static_cast<int32_t>((uint32_t{v[0]} << 16) | v[1]);
  const auto right = static_cast<int32_t>((uint32_t{v[2]} << 16) | v[3]);
  EXPECT_NEAR(left, 2 * 4096, 1);
  EXPECT_NEAR(right, -4096, 1);
  ASSERT_EQ(d.WriteSingle(2000 * kMs, kClearPosition, 3), ModbusException::kNone);
  EXPECT_EQ(Read(d, 2000 * kMs, kEncoderLeftLow), 0);
}

TEST(Zlac8015d, WatchdogStopsWheelsWithinTimeoutPlusDecelRamp) {
  Zlac8015d d;
  d.Advance(0);
  ASSERT_EQ(d.WriteSingle(0, kCommOfflineMs, 500), ModbusException::kNone);
  ASSERT_EQ(d.WriteSingle(0, kDecelTimeLeft, 1000), ModbusException::kNone);
  ASSERT_EQ(d.WriteSingle(0, kDecelTimeRight, 1000), ModbusException::kNone);
  Enable(d, 0);
  SetSpeeds(d, 0, 200, -200);
  d.Advance(400 * kMs);
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 200.0, 1e-9);  // still commanded
  // Last request at t = 0; the watchdog fires at 500 ms; 200 rpm at 1000 ms/1000 rpm = 200 ms.
  d.Advance(499 * kMs);
  EXPECT_FALSE(d.watchdog_tripped());
  d.Advance(501 * kMs);
  EXPECT_TRUE(d.watchdog_tripped());
  d.Advance(700 * kMs);
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 0.0, 1e-9);
  EXPECT_NEAR(d.output(Wheel::kRight).speed_rpm, 0.0, 1e-9);
  // Traffic resumes: the drive answers, but the wheels stay stopped until commanded again.
  EXPECT_EQ(Read(d, 800 * kMs, kTargetSpeedLeft), 0);
  EXPECT_FALSE(d.watchdog_tripped());
}

TEST(Zlac8015d, WatchdogOffByDefault) {
  Zlac8015d d;
  d.Advance(0);
  Enable(d, 0);
  SetSpeeds(d, 0, 100, 100);
  d.Advance(10'000 * kMs);
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 100.0, 1e-9);
}

TEST(Zlac8015d, FaultDisablesUntilClearedAndReEnabled) {
  Zlac8015d d;
  d.Advance(0);
  Enable(d, 0);
  SetSpeeds(d, 0, 100, 100);
  d.Advance(1000 * kMs);
  d.RaiseFault(Wheel::kRight, kFaultOverCurrent);
  EXPECT_EQ(Read(d, 1000 * kMs, kFaultRight), kFaultOverCurrent);
  d.Advance(3000 * kMs);
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 0.0, 1e-9);  // both channels stop
  EXPECT_FALSE(d.output(Wheel::kLeft).enabled);
  // Enable is refused while the alarm stands.
  ASSERT_EQ(d.WriteSingle(3000 * kMs, kControlWord, kCmdEnable), ModbusException::kNone);
  d.Advance(4000 * kMs);
  EXPECT_FALSE(d.output(Wheel::kLeft).enabled);
  ASSERT_EQ(d.WriteSingle(4000 * kMs, kControlWord, kCmdClearAlarm), ModbusException::kNone);
  ASSERT_EQ(d.WriteSingle(4000 * kMs, kControlWord, kCmdEnable), ModbusException::kNone);
  d.Advance(6000 * kMs);
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 100.0, 1e-9);
}

TEST(Zlac8015d, EmergencyStopIsQuickAndLatches) {
  Zlac8015d d;
  d.Advance(0);
  ASSERT_EQ(d.WriteSingle(0, kDecelTimeLeft, 5000), ModbusException::kNone);  // slow decel
  Enable(d, 0);
  SetSpeeds(d, 0, 300, 300);
  d.Advance(2000 * kMs);
  ASSERT_EQ(d.WriteSingle(2000 * kMs, kControlWord, kCmdEmergencyStop), ModbusException::kNone);
  d.Advance(2020 * kMs);  // 300 rpm at the quick-stop rate (1000 rpm / 50 ms) takes 15 ms
  EXPECT_NEAR(d.output(Wheel::kLeft).speed_rpm, 0.0, 1e-9);
  ASSERT_EQ(d.WriteSingle(2020 * kMs, kControlWord, kCmdEnable), ModbusException::kNone);
  d.Advance(3000 * kMs);
  EXPECT_FALSE(d.output(Wheel::kLeft).enabled);  // latched until the alarm is cleared
}

TEST(Zlac8015d, StopCommandsAreStampedWhenTheyEndCommandedMotion) {
  Zlac8015d d;
  d.Advance(0);
  EXPECT_EQ(d.last_stop_command_ns(), 0);
  SetSpeeds(d, 10 * kMs, 0, 0);  // not moving: nothing stopped
  Enable(d, 20 * kMs);
  SetSpeeds(d, 30 * kMs, 0, 0);
  EXPECT_EQ(d.last_stop_command_ns(), 0);
  SetSpeeds(d, 40 * kMs, 100, 100);
  SetSpeeds(d, 50 * kMs, 0, 100);  // one wheel still commanded
  EXPECT_EQ(d.last_stop_command_ns(), 0);
  SetSpeeds(d, 60 * kMs, 0, 0);
  EXPECT_EQ(d.last_stop_command_ns(), 60 * kMs);
  SetSpeeds(d, 70 * kMs, 0, 0);  // a repeated zero is not a new stop
  EXPECT_EQ(d.last_stop_command_ns(), 60 * kMs);
  SetSpeeds(d, 80 * kMs, -50, 0);
  ASSERT_EQ(d.WriteSingle(90 * kMs, kControlWord, kCmdEmergencyStop), ModbusException::kNone);
  EXPECT_EQ(d.last_stop_command_ns(), 90 * kMs);
  ASSERT_EQ(d.WriteSingle(100 * kMs, kControlWord, kCmdClearAlarm), ModbusException::kNone);
  Enable(d, 110 * kMs);  // the old target is live again
  ASSERT_EQ(d.WriteSingle(120 * kMs, kControlWord, kCmdDisable), ModbusException::kNone);
  EXPECT_EQ(d.last_stop_command_ns(), 120 * kMs);
}

TEST(Zlac8015d, BatterySagsUnderLoadAndLowBatteryFaults) {
  Zlac8015d d;
  d.Advance(0);
  const double rest = d.bus_voltage();
  Enable(d, 0);
  SetSpeeds(d, 0, 300, 300);
  d.Advance(1000 * kMs);
  EXPECT_LT(d.bus_voltage(), rest - 0.1);
  d.SetBatteryStateOfCharge(0.0);
  d.Advance(1100 * kMs);
  EXPECT_TRUE(Read(d, 1100 * kMs, kFaultLeft) & kFaultUnderVoltage);
}

}  // namespace
}  // namespace soi::sim
