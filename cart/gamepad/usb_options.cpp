// Options of the libusb gamepad backend: pure, built with or without libusb.
#include <array>
#include <cstdio>

#include "soi/cart/gamepad/usb_gamepad.hpp"

namespace soi::cart::gamepad {

namespace {

constexpr std::array<Xbox360Button, 15> kButtons = {Xbox360Button::kDpadUp,
                                                    Xbox360Button::kDpadDown,
                                                    Xbox360Button::kDpadLeft,
                                                    Xbox360Button::kDpadRight,
                                                    Xbox360Button::kStart,
                                                    Xbox360Button::kBack,
                                                    Xbox360Button::kLeftStick,
                                                    Xbox360Button::kRightStick,
                                                    Xbox360Button::kLeftShoulder,
                                                    Xbox360Button::kRightShoulder,
                                                    Xbox360Button::kGuide,
                                                    Xbox360Button::kA,
                                                    Xbox360Button::kB,
                                                    Xbox360Button::kX,
                                                    Xbox360Button::kY};

// "045e:028e" -> ids; false when it is not two 4-digit hex numbers.
bool ParseIds(const std::string& s, std::uint16_t* vendor, std::uint16_t* product) {
  if (s.size() != 9 || s[4] != ':') return false;
  auto hex = [](const std::string& h, std::uint16_t* out) {
    unsigned v = 0;
    for (char c : h) {
      const int d = (c >= '0' && c <= '9')   ? c - '0'
                    : (c >= 'a' && c <= 'f') ? c - 'a' + 10
                    : (c >= 'A' && c <= 'F') ? c - 'A' + 10
                                             : -1;
      if (d < 0) return false;
      v = v * 16 + static_cast<unsigned>(d);
    }
    *out = static_cast<std::uint16_t>(v);
    return true;
  };
  return hex(s.substr(0, 4), vendor) && hex(s.substr(5, 4), product);
}

}  // namespace

GamepadMapping ParseGamepadMapping(const config::Node& node) {
  GamepadMapping m;
  m.dead_zone = node.Number("dead_zone", config::NumberSpec::Range(0, 0.95), m.dead_zone);
  m.trigger_threshold =
      node.Number("trigger_threshold", config::NumberSpec::Range(0.01, 0.99), m.trigger_threshold);
  const config::Node deadman = node["deadman"];
  if (!deadman.defined() || deadman.IsNull()) return m;
  std::vector<std::string_view> names;
  names.reserve(std::size(kButtons) + 2);
  for (Xbox360Button b : kButtons) names.push_back(Xbox360ButtonName(b));
  names.push_back("left_trigger");
  names.push_back("right_trigger");
  // One name or a list of names.
  std::vector<config::Node> items =
      deadman.IsSequence() ? deadman.Elements(1, names.size()) : std::vector{deadman};
  m.deadman_buttons = 0;
  m.deadman_left_trigger = m.deadman_right_trigger = false;
  for (const config::Node& item : items) {
    const std::size_t i = item.AsEnumIndex(names, names.size() - 1);
    if (i < kButtons.size()) {
      m.deadman_buttons |= static_cast<std::uint16_t>(kButtons[i]);
    } else if (names[i] == "left_trigger") {
      m.deadman_left_trigger = true;
    } else {
      m.deadman_right_trigger = true;
    }
  }
  return m;
}

Status UsbGamepadOptions::Validate() const {
  if (interface_number < 0 || interface_number > 255) {
    return InvalidArgument("gamepad.interface: " + std::to_string(interface_number) +
                           ", expected 0..255");
  }
  if (reopen_ms < 10)
    return InvalidArgument("gamepad.reopen_ms: " + std::to_string(reopen_ms) + ", expected >= 10");
  return mapping.Validate();
}

UsbGamepadOptions ParseUsbGamepadOptions(const config::Node& node) {
  UsbGamepadOptions o;
  node.ExpectMap({"type", "device", "interface", "dead_zone", "deadman", "trigger_threshold",
                  "reopen_ms", "required"});
  if (!node.IsMap()) return o;
  if (node.Has("type") && node["type"].AsString() != "usb")
    node["type"].ErrorExpected("'usb' (this section is read by the libusb backend)");
  if (node.Has("device")) {
    const config::Node d = node["device"];
    if (!ParseIds(d.AsString(), &o.vendor_id, &o.product_id))
      d.ErrorExpected("vendor:product as two 4-digit hex numbers, e.g. '045e:028e'");
  }
  o.interface_number = static_cast<int>(node.Integer("interface", 0, 255, o.interface_number));
  o.reopen_ms = static_cast<int>(node.Integer("reopen_ms", 10, 600000, o.reopen_ms));
  o.required = node.Bool("required", o.required);
  o.mapping = ParseGamepadMapping(node);
  return o;
}

}  // namespace soi::cart::gamepad
