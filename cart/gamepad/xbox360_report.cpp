#include "soi/cart/gamepad/xbox360_report.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "soi/common/core/text.hpp"

namespace soi::cart::gamepad {

namespace {

std::int16_t Int16Le(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(b[at] | (b[at + 1] << 8)));
}

// Radial dead zone on one stick, written into out[0], out[1].
void DeadZone(double x, double y, double zone, double* ox, double* oy) {
  const double m = std::hypot(x, y);
  if (m <= zone || m == 0) {
    *ox = *oy = 0;
    return;
  }
  const double scaled = std::min(1.0, (m - zone) / (1.0 - zone));
  *ox = std::clamp(x / m * scaled, -1.0, 1.0);
  *oy = std::clamp(y / m * scaled, -1.0, 1.0);
}

}  // namespace

Result<Xbox360Report> ParseXbox360Report(std::span<const std::uint8_t> b) {
  if (b.empty()) return ParseError("xbox360 report: empty, expected 20 bytes");
  if (b[0] != 0x00) {
    return ParseError("xbox360 report: byte 0 (message type) is " + Hex(b[0], 2) +
                      ", expected 0x00 (input report)");
  }
  if (b.size() < 2)
    return ParseError("xbox360 report: 1 byte, expected 20 (byte 1, the length, is missing)");
  if (b[1] != kXbox360ReportBytes)
    return ParseError("xbox360 report: byte 1 (length) is " + Hex(b[1], 2) + ", expected 0x14");
  if (b.size() != kXbox360ReportBytes) {
    return ParseError("xbox360 report: " + std::to_string(b.size()) +
                      " bytes, expected 20 (as byte 1 says)");
  }
  Xbox360Report r;
  r.buttons = static_cast<std::uint16_t>(b[2] | (b[3] << 8));
  r.left_trigger = b[4];
  r.right_trigger = b[5];
  r.left_x = Int16Le(b, 6);
  r.left_y = Int16Le(b, 8);
  r.right_x = Int16Le(b, 10);
  r.right_y = Int16Le(b, 12);
  return r;
}

std::string_view Xbox360ButtonName(Xbox360Button b) {
  switch (b) {
    case Xbox360Button::kDpadUp: return "dpad_up";
    case Xbox360Button::kDpadDown: return "dpad_down";
    case Xbox360Button::kDpadLeft: return "dpad_left";
    case Xbox360Button::kDpadRight: return "dpad_right";
    case Xbox360Button::kStart: return "start";
    case Xbox360Button::kBack: return "back";
    case Xbox360Button::kLeftStick: return "left_stick";
    case Xbox360Button::kRightStick: return "right_stick";
    case Xbox360Button::kLeftShoulder: return "left_shoulder";
    case Xbox360Button::kRightShoulder: return "right_shoulder";
    case Xbox360Button::kGuide: return "guide";
    case Xbox360Button::kA: return "a";
    case Xbox360Button::kB: return "b";
    case Xbox360Button::kX: return "x";
    case Xbox360Button::kY: return "y";
  }
  return {};
}

Status GamepadMapping::Validate() const {
  if (!(dead_zone >= 0 && dead_zone < 1)) {
    return InvalidArgument("gamepad.dead_zone: " + std::to_string(dead_zone) +
                           ", expected a fraction in [0, 1)");
  }
  if (!(trigger_threshold > 0 && trigger_threshold < 1)) {
    return InvalidArgument("gamepad.trigger_threshold: " + std::to_string(trigger_threshold) +
                           ", expected a fraction in (0, 1)");
  }
  if (deadman_buttons == 0 && !deadman_left_trigger && !deadman_right_trigger)
    return InvalidArgument("gamepad.deadman: empty, expected at least one button or trigger");
  return Status::Ok();
}

double ScaleAxis(std::int16_t raw) {
  return raw >= 0 ? raw / 32767.0 : raw / 32768.0;
}

hal::GamepadState ToGamepadState(const Xbox360Report& r, const GamepadMapping& m,
                                 std::int64_t stamp_ns) {
  hal::GamepadState s;
  s.connected = true;
  s.stamp_ns = stamp_ns;
  DeadZone(ScaleAxis(r.left_x), ScaleAxis(r.left_y), m.dead_zone, &s.axes[0], &s.axes[1]);
  DeadZone(ScaleAxis(r.right_x), ScaleAxis(r.right_y), m.dead_zone, &s.axes[2], &s.axes[3]);
  using hal::GamepadButton;
  constexpr std::array<std::pair<Xbox360Button, GamepadButton>, 8> kMap = {{
      {Xbox360Button::kA, GamepadButton::kA},
      {Xbox360Button::kB, GamepadButton::kB},
      {Xbox360Button::kX, GamepadButton::kX},
      {Xbox360Button::kY, GamepadButton::kY},
      {Xbox360Button::kLeftShoulder, GamepadButton::kLeftShoulder},
      {Xbox360Button::kRightShoulder, GamepadButton::kRightShoulder},
      {Xbox360Button::kBack, GamepadButton::kBack},
      {Xbox360Button::kStart, GamepadButton::kStart},
  }};
  for (const auto& [pad, hal_button] : kMap)
    if (r.pressed(pad)) s.buttons |= static_cast<std::uint32_t>(hal_button);
  const double threshold = m.trigger_threshold * 255.0;
  s.deadman = (r.buttons & m.deadman_buttons) != 0 ||
              (m.deadman_left_trigger && r.left_trigger > threshold) ||
              (m.deadman_right_trigger && r.right_trigger > threshold);
  return s;
}

}  // namespace soi::cart::gamepad
