// The Xbox 360 wired controller's input report (interrupt IN, interface 0), parsed from bytes,
// and its mapping onto hal::GamepadState (radial dead zone, y up positive, deadman).
//
//   byte 0      message type, 0x00 = input report (0x01 LED, 0x02 ..., 0x03 rumble are others)
//   byte 1      report length, 0x14 (20)
//   bytes 2-3   buttons, little-endian bits (Xbox360Button)
//   byte 4, 5   left and right trigger, 0..255
//   bytes 6-13  left x, left y, right x, right y: int16 little-endian; y is positive up
//   bytes 14-19 unused
//
// Pure functions and value types: thread-safe.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"
#include "soi/common/hal/gamepad.hpp"

namespace soi::cart::gamepad {

inline constexpr std::size_t kXbox360ReportBytes = 20;

// Bits of bytes 2-3 taken as one little-endian uint16.
enum class Xbox360Button : std::uint16_t {
  kDpadUp = 1u << 0,
  kDpadDown = 1u << 1,
  kDpadLeft = 1u << 2,
  kDpadRight = 1u << 3,
  kStart = 1u << 4,
  kBack = 1u << 5,
  kLeftStick = 1u << 6,  // stick clicks
  kRightStick = 1u << 7,
  kLeftShoulder = 1u << 8,   // LB
  kRightShoulder = 1u << 9,  // RB
  kGuide = 1u << 10,
  kA = 1u << 12,
  kB = 1u << 13,
  kX = 1u << 14,
  kY = 1u << 15,
};

struct Xbox360Report {
  std::uint16_t buttons = 0;
  std::uint8_t left_trigger = 0, right_trigger = 0;
  std::int16_t left_x = 0, left_y = 0, right_x = 0, right_y = 0;
  bool pressed(Xbox360Button b) const { return (buttons & static_cast<std::uint16_t>(b)) != 0; }
};

// kParseError naming the byte and what was expected for anything but a 20-byte input report.
Result<Xbox360Report> ParseXbox360Report(std::span<const std::uint8_t> bytes);

// Button names for configs ("a", "right_shoulder", "dpad_up", ...); empty when unknown.
std::string_view Xbox360ButtonName(Xbox360Button b);

struct GamepadMapping {
  // Radial dead zone as a fraction of full deflection, in [0, 1): a stick inside it reads 0,
  // outside it the magnitude is rescaled so the edge of the zone is 0 and full deflection 1.
  double dead_zone = 0.15;
  // The deadman is held while any of these buttons is held or a listed trigger is past
  // `trigger_threshold` (a fraction of full travel). Default: RB or the right trigger.
  std::uint16_t deadman_buttons = static_cast<std::uint16_t>(Xbox360Button::kRightShoulder);
  bool deadman_left_trigger = false;
  bool deadman_right_trigger = true;
  double trigger_threshold = 0.5;
  Status Validate() const;  // kInvalidArgument naming the field
};

// Full-scale int16 to [-1, 1]: -32768 gives exactly -1, 32767 exactly 1.
double ScaleAxis(std::int16_t raw);

// The report as the HAL sees it (connected, stamped `stamp_ns`): sticks through the dead zone,
// the eight HAL buttons, the deadman.
hal::GamepadState ToGamepadState(const Xbox360Report& r, const GamepadMapping& m,
                                 std::int64_t stamp_ns);

}  // namespace soi::cart::gamepad
