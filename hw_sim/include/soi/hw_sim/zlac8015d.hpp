// Simulated ZLAC8015D-class dual-channel hub-servo driver: its Modbus holding-register map and
// the dynamics behind it (velocity mode with accel/decel ramps, encoders, currents, a battery
// with sag, fault bits, the communication-offline watchdog). docs/modbus-drive.md is the map.
//
// This class is the drive's *logic*; ModbusDriveServer (modbus_server.hpp) puts it on a wire.
// Time is passed in explicitly (ns on the simulator's clock) so lockstep tests are exact.
// Thread-safe: every public method takes the internal mutex (the Modbus server thread and the
// physics thread both call it).
#pragma once

#include <array>
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>

namespace soi::sim {

// Modbus exception codes the drive answers with (Modbus application protocol v1.1b3, 7).
enum class ModbusException : uint8_t {
  kNone = 0,
  kIllegalFunction = 0x01,
  kIllegalDataAddress = 0x02,
  kIllegalDataValue = 0x03,
};

namespace zlac {
// Holding registers (addresses as on the wire).
inline constexpr uint16_t kCommOfflineMs = 0x2000;  // watchdog, ms; 0 = off (factory default)
inline constexpr uint16_t kClearPosition = 0x2005;  // write 1 = left, 2 = right, 3 = both
inline constexpr uint16_t kOperatingMode =
    0x200D;  // 1 position rel, 2 position abs, 3 velocity, 4 torque
inline constexpr uint16_t kControlWord =
    0x200E;  // 0x05 e-stop, 0x06 clear alarm, 0x07 disable, 0x08 enable
inline constexpr uint16_t kAccelTimeLeft = 0x2080;  // ms per kRampReferenceRpm
inline constexpr uint16_t kAccelTimeRight = 0x2081;
inline constexpr uint16_t kDecelTimeLeft = 0x2082;
inline constexpr uint16_t kDecelTimeRight = 0x2083;
inline constexpr uint16_t kTargetSpeedLeft = 0x2088;  // signed rpm
inline constexpr uint16_t kTargetSpeedRight = 0x2089;
inline constexpr uint16_t kBusVoltage = 0x20A1;        // 0.01 V
inline constexpr uint16_t kMotorTemperature = 0x20A4;  // high byte left, low byte right, deg C
inline constexpr uint16_t kFaultLeft = 0x20A5;
inline constexpr uint16_t kFaultRight = 0x20A6;
inline constexpr uint16_t kEncoderLeftHigh = 0x20A7;  // int32 counts, high word first
inline constexpr uint16_t kEncoderLeftLow = 0x20A8;
inline constexpr uint16_t kEncoderRightHigh = 0x20A9;
inline constexpr uint16_t kEncoderRightLow = 0x20AA;
inline constexpr uint16_t kActualSpeedLeft = 0x20AB;  // 0.1 rpm, signed
inline constexpr uint16_t kActualSpeedRight = 0x20AC;
inline constexpr uint16_t kCurrentLeft = 0x20AD;  // 0.1 A, signed
inline constexpr uint16_t kCurrentRight = 0x20AE;

// Control words.
inline constexpr uint16_t kCmdEmergencyStop = 0x05;
inline constexpr uint16_t kCmdClearAlarm = 0x06;
inline constexpr uint16_t kCmdDisable = 0x07;
inline constexpr uint16_t kCmdEnable = 0x08;

// Fault bits (registers 0x20A5/0x20A6).
inline constexpr uint16_t kFaultOverVoltage = 0x0001;
inline constexpr uint16_t kFaultUnderVoltage = 0x0002;
inline constexpr uint16_t kFaultOverCurrent = 0x0004;
inline constexpr uint16_t kFaultOverload = 0x0008;
inline constexpr uint16_t kFaultEncoder = 0x0020;
inline constexpr uint16_t kFaultSpeed = 0x0040;
inline constexpr uint16_t kFaultHall = 0x0200;
inline constexpr uint16_t kFaultOverTemperature = 0x0400;

inline constexpr int kMaxSpeedRpm = 3000;  // velocity-mode command range
inline constexpr int kMaxRampMs = 32767;
inline constexpr double kRampReferenceRpm = 1000.0;  // accel/decel time is ms per this change
}  // namespace zlac

enum class Wheel : int { kLeft = 0, kRight = 1 };

struct DriveParams {
  int counts_per_revolution = 4096;      // encoder counts per wheel revolution
  double battery_open_circuit_v = 25.2;  // full 6S-class pack
  double battery_empty_v = 19.5;         // open-circuit voltage when empty
  double battery_capacity_ah = 10.0;
  double battery_internal_ohm = 0.08;
  double under_voltage_v = 20.0;       // below this both channels raise kFaultUnderVoltage
  double idle_current_a = 0.3;         // per channel when enabled
  double current_per_rpm_a = 0.01;     // running current per rpm of speed
  double current_per_accel_a = 0.001;  // per rpm/s of acceleration
  double peak_current_a = 30.0;        // per channel; the drive limits current here
  double bus_filter_s = 0.02;          // bus-voltage measurement filter (time constant)
};

// What the drive applies to the wheels, for the cart physics.
struct WheelOutput {
  double speed_rpm = 0;  // actual (ramped) speed the motor drives, signed
  bool enabled = false;
};

class Zlac8015d {
 public:
  explicit Zlac8015d(DriveParams params = {});

  // --- Modbus side (the server calls these for each request addressed to this drive) ---
  // Every request resets the communication watchdog.
  ModbusException ReadHolding(int64_t now_ns, uint16_t address, std::span<uint16_t> out);
  ModbusException WriteSingle(int64_t now_ns, uint16_t address, uint16_t value);
  // FC16: all-or-nothing (validated before anything is applied).
  ModbusException WriteMultiple(int64_t now_ns, uint16_t address, std::span<const uint16_t> values);

  // --- simulator side ---
  // Advances the dynamics to `now_ns` (ramps, encoders, battery, watchdog).
  void Advance(int64_t now_ns);
  WheelOutput output(Wheel w) const;
  // Physics feedback: the wheel actually turned this many revolutions since the last call
  // (differs from the commanded motion under slip or when blocked); drives the encoder.
  void AddWheelRevolutions(Wheel w, double revolutions);
  // When set, encoders follow the motor speed directly (no physics attached).
  void SetEncodersFollowMotor(bool follow);
  // Scripted motion (benchmark mode): the actual-speed registers report these rpm (left, right)
  // instead of the ramped motor speed; nullopt goes back to the motor.
  void SetSpeedFeedback(std::optional<std::array<double, 2>> rpm);

  // --- fault injection ---
  void RaiseFault(Wheel w, uint16_t bits);
  void SetBatteryStateOfCharge(double soc);  // 0..1
  double battery_state_of_charge() const;
  double bus_voltage() const;
  bool watchdog_tripped() const;  // the watchdog stopped the wheels and no request came since
  // Simulator time of the latest write that took the wheels from commanded motion to a stop
  // (both targets zero, disable or e-stop); 0 before any. Safety latency is measured from the
  // drive's side with it, independently of what the cart reports about itself.
  int64_t last_stop_command_ns() const;

 private:
  struct Channel {
    int16_t target_rpm = 0;
    double actual_rpm = 0;
    uint16_t accel_ms = 500;
    uint16_t decel_ms = 500;
    uint16_t fault = 0;
    double encoder = 0;  // counts, fractional so slow motion accumulates
    double current_a = 0;
    double accel_rpm_s = 0;
  };
  static bool Readable(uint16_t address);
  static bool Writable(uint16_t address);
  ModbusException ValidateWrite(uint16_t address, uint16_t value) const;
  void ApplyWrite(uint16_t address, uint16_t value);
  uint16_t ReadRegister(uint16_t address) const;
  void NoteRequest(int64_t now_ns);
  void AdvanceLocked(int64_t now_ns);
  bool Running() const;
  bool Commanding() const;  // running with a nonzero target on a wheel

  mutable std::mutex mu_;
  DriveParams params_;
  std::array<Channel, 2> ch_;
  uint16_t comm_offline_ms_ = 0;
  uint16_t mode_ = 3;
  bool enabled_ = false;
  bool estopped_ = false;
  bool encoders_follow_motor_ = true;
  std::optional<std::array<double, 2>> speed_feedback_;
  bool watchdog_tripped_ = false;
  int64_t last_request_ns_ = 0;
  int64_t last_stop_command_ns_ = 0;
  int64_t now_ns_ = 0;
  bool started_ = false;
  double soc_ = 1.0;
  double bus_v_ = 25.2;
};

}  // namespace soi::sim
