// MotorDrive: the two wheel motors of the differential-drive cart, behind one drive (a
// ZLAC8015D-class dual-channel servo driver over Modbus, or the simulator's).
//
// Safety contract (docs/architecture.md, "Safety on the cart"): Write sets both wheels in one
// transaction, so the wheels never disagree about whether the cart moves; a failed Read or Write
// latches a fault in the backend, after which Write refuses to move until ClearFaults; Activate
// arms the drive's own communication watchdog so the wheels stop even if the daemon dies.
#pragma once

#include <cstdint>

#include "soi/common/hal/device.hpp"

namespace soi::hal {

// Wheel angular speeds in rad/s, positive = that wheel rolls the cart forward (backends
// handle mirrored motor mounting).
struct WheelSpeeds {
  double left = 0;
  double right = 0;
};

struct DriveFeedback {
  std::int64_t stamp_ns = 0;  // when the drive was read (the control loop's clock)
  WheelSpeeds speed;          // measured, rad/s
  // Accumulated wheel rotation in radians since Activate (from the encoders; wrap-free).
  double left_angle_rad = 0;
  double right_angle_rad = 0;
  std::int64_t left_counts = 0, right_counts = 0;   // raw encoder counts
  std::uint16_t left_faults = 0, right_faults = 0;  // the drive's fault bits
  double bus_voltage = 0;                           // V
  double left_current = 0, right_current = 0;       // A
  bool enabled = false;
};

struct MotorDriveConfig {
  double wheel_diameter_m = 0.165;
  double track_width_m = 0.40;
  int counts_per_revolution = 4096;
  int watchdog_ms = 500;  // written to the drive at Activate; 0 leaves it off (unsafe)
  int accel_ms = 300;     // drive ramps (ms per 1000 rpm on ZLAC8015D)
  int decel_ms = 300;
  double max_wheel_rad_s = 10.0;  // commands are clamped here
};

class MotorDrive : public Device {
 public:
  // Both wheels in one transaction. Refused (kFailedPrecondition) while a fault is latched.
  virtual Status Write(const WheelSpeeds& command) = 0;
  virtual Status Read(DriveFeedback* feedback) = 0;
  // Immediate stop of both wheels through the drive's quick stop; latches until ClearFaults.
  virtual Status EmergencyStop() = 0;
  // Clears the drive's alarms and this backend's latched fault, then re-enables.
  virtual Status ClearFaults() = 0;
  // The fault latched by a failed transaction or a drive alarm, ok when none.
  virtual Status latched_fault() const = 0;
};

}  // namespace soi::hal
