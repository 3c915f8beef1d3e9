// MotorDrive backend for a ZLAC8015D-class dual-channel hub-servo driver over libmodbus, RTU
// (a serial device, usually an RS-485 adapter) or TCP (a gateway, or the simulator on
// loopback). docs/modbus-drive.md has the register map and, in "Cart side", this backend's
// transactions per cycle and failure policy.
//
// Per cycle: Write is one FC16 of both target speeds (0x2088/0x2089); Read is one FC03 block
// of 0x20A5..0x20AE (fault bits, encoders, actual speeds, currents), plus every
// `status_read_period` cycles the bus voltage (0x20A1) and the mode/control word (0x200D/0x200E)
// in two more FC03s (0x20A2/0x20A3 are no registers, so no single block spans them).
//
// Failure policy: any failed transaction or a drive alarm latches a fault and stops *both*
// wheels (a best-effort zero-speed FC16, repeated on every later call until the drive takes it);
// Write refuses until ClearFaults, which repeats the bring-up.
//
// Thread-safety: bound to one thread, the cart's control loop (as every hal::Device).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "soi/cart/drive/conversions.hpp"
#include "soi/common/config/yaml.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/hal/motor_drive.hpp"

namespace soi::cart::drive {

namespace detail {
class ModbusLink;
}

enum class ModbusTransport { kRtu, kTcp };

struct Zlac8015dOptions {
  ModbusTransport transport = ModbusTransport::kRtu;
  // RTU
  std::string device = "/dev/ttyUSB0";
  int baud = 115200;
  char parity = 'N';  // 'N', 'E', 'O' (config: none | even | odd)
  int data_bits = 8;
  int stop_bits = 1;
  // Ask for the kernel's RS-485 mode; a device without it (ENOTTY, e.g. a pty) is a warning.
  bool rs485 = false;
  // TCP
  std::string host = "127.0.0.1";
  int port = 502;

  int slave_id = 1;  // RTU slave id / TCP unit id, 1..247
  int response_timeout_ms = 50;
  int read_retries = 1;
  int write_retries = 0;        // a stale retried speed is worse than a stop
  bool right_mirrored = true;   // the right motor is mounted mirrored: +rpm rolls it backward
  int status_read_period = 10;  // cycles between bus voltage / control word reads; >= 1
  int stop_timeout_ms = 3000;   // longest wait for the wheels to stop on Deactivate
  hal::MotorDriveConfig drive;
};

// Reads a drive section (`{type: zlac8015d, transport: rtu, device: /dev/ttyUSB0, ...}`).
// Errors (unknown keys with "did you mean", out-of-range values, a missing device or host for
// the transport) are recorded on the node's Document; the caller checks its status().
Zlac8015dOptions ParseZlac8015dOptions(const config::Node& node);

class Zlac8015dDrive final : public hal::MotorDrive {
 public:
  // `clock` stamps feedback and times the wait for the wheels to stop; it must outlive this.
  Zlac8015dDrive(Zlac8015dOptions options, Clock& clock);
  // Still active: writes zero targets and disables (best effort, one try each).
  ~Zlac8015dDrive() override;

  // "zlac8015d:/dev/ttyUSB0@1" or "zlac8015d:tcp:127.0.0.1:502@1".
  std::string name() const override;

  Status Write(const hal::WheelSpeeds& command) override;
  // Fills `feedback` whenever the feedback block (0x20A5..0x20AE) was read, even when the call
  // then reports a new drive alarm or a failed status read; leaves it untouched when that block
  // fails. left_counts/right_counts are wrap-free motor counts since Activate, in the motor's
  // own sense (the mirrored right motor counts down going forward); the angles and speeds are
  // the wheels', forward positive. A drive alarm is reported by the Read that finds it; later
  // Reads return ok with feedback while it stays latched (latched_fault() keeps it).
  Status Read(hal::DriveFeedback* feedback) override;
  Status EmergencyStop() override;
  Status ClearFaults() override;
  Status latched_fault() const override { return latched_; }

  // Non-fatal problems met by Configure / Activate (RS-485 mode refused, watchdog off).
  const std::vector<std::string>& warnings() const { return warnings_; }
  const Zlac8015dOptions& options() const { return options_; }
  // Counts of transactions since Configure, for the daemon's status page.
  struct Counters {
    std::uint64_t transactions = 0;
    std::uint64_t failures = 0;
  };
  Counters counters() const { return counters_; }

 protected:
  Status OnConfigure() override;
  Status OnActivate() override;
  Status OnDeactivate() override;
  Status OnCleanup() override;

 private:
  Status Bringup(bool reset_origin);
  // One transaction through the link, counted; a failure latches.
  Status Transact(Status s);
  void Latch(const Status& s);
  // The zero-speed FC16 both wheels get after a fault; true when the drive took it.
  bool WriteZero();
  Status WriteTargets(std::int16_t left_rpm, std::int16_t right_rpm);
  Status ReadStatusRegisters();

  Zlac8015dOptions options_;
  Clock& clock_;
  std::unique_ptr<detail::ModbusLink> link_;
  std::vector<std::string> warnings_;
  Status latched_;
  bool zero_pending_ = false;  // a stop after a fault has not reached the drive yet
  std::int16_t last_left_rpm_ = 0, last_right_rpm_ = 0;  // last targets sent (motor sense)
  int cycles_since_status_ = 0;
  bool enabled_ = false;
  double bus_voltage_ = 0;
  EncoderUnwrapper left_enc_, right_enc_;
  Counters counters_;
};

}  // namespace soi::cart::drive
