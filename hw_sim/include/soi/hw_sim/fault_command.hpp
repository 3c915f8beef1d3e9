// Fault-injection commands, after PX4's `failure <component> <type>`: one line of text, given on
// soi-sim's command line (--fault "...", repeatable) or through its control socket.
//
//   failure drive off|dead [id N]       drive not answering (all drives, or slave N)
//   failure drive on [id N]             answering again
//   failure drive crc RATE              CRC errors on a fraction RATE in [0, 1] of frames
//   failure drive latency MS            extra answer latency
//   failure drive fault left|right|both BITS [id N]   raise fault bits (a number, or a name:
//                                        over_voltage under_voltage over_current overload
//                                        encoder speed hall over_temperature)
//   failure wheels slip FRACTION SECONDS  wheel slip burst
//   failure camera stall SECONDS | drop RATE | black RATE | ok
//   failure estop press | release
//   failure bumper front|rear hit | release
//   failure battery low [SOC]            state of charge (default 0.05)
//   failure disk full                    the cart's data disk reports no space
//   failure power loss                   both processes killed
//
// Any command may end with `at T` (seconds of simulator time); without it, it applies now.
// Value types; parsing is pure and thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"

namespace soi::sim {

enum class FaultKind {
  kDriveOff,
  kDriveOn,
  kDriveCrc,
  kDriveWrong,  // replies with a good CRC but the wrong slave, function, length or address
  kDriveLatency,
  kDriveFaultBits,
  kWheelSlip,
  kCameraStall,
  kCameraDrop,
  kCameraBlack,
  kCameraGarbage,  // frames with another size, geometry or a stamp before their predecessor's
  kCameraOk,
  kEstopPress,
  kEstopRelease,
  kBumperHit,
  kBumperRelease,
  kGpioLost,
  kGpioOk,
  kBatteryLow,
  kDiskFull,
  kPowerLoss,
};

std::string_view FaultKindName(FaultKind k);

struct FaultCommand {
  FaultKind kind = FaultKind::kDriveOff;
  // kDriveOff / kDriveOn: one slave, or all when absent; kDriveFaultBits: one slave, or the
  // cart's drive when absent.
  std::optional<int> drive_id;
  double value = 0;                  // rate, ms, fraction, seconds or state of charge, by kind
  double duration_s = 0;             // kWheelSlip
  std::uint16_t fault_bits = 0;      // kDriveFaultBits
  bool left = false, right = false;  // kDriveFaultBits: which channels
  bool front = false;                // kBumperHit / kBumperRelease: front or rear
  std::optional<double> at_s;        // when, in simulator seconds; now when absent

  // The canonical text of the command (parses back to the same command).
  std::string ToString() const;
};

// Parses one command. Errors name the word (by position, from 1) and what was expected:
//   "failure drive crc 2: word 4 '2': expected a rate in [0, 1]".
Result<FaultCommand> ParseFaultCommand(std::string_view line);

}  // namespace soi::sim
