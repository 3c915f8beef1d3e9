// Gamepad: the physical remote control on the cart (as in the paper's capture system). Backends:
// libusb (HID interrupt transfers, Xbox 360 class pads) and the simulator's.
#pragma once

#include <array>
#include <cstdint>

#include "soi/common/hal/device.hpp"

namespace soi::hal {

struct GamepadState {
  bool connected = false;
  std::int64_t stamp_ns = 0;
  // Sticks in [-1, 1] after the dead zone: left x/y, right x/y (y up is positive).
  std::array<double, 4> axes{};
  std::uint32_t buttons = 0;  // bit per GamepadButton
  bool deadman = false;       // the button that must be held for motion
};

enum class GamepadButton : std::uint32_t {
  kA = 1u << 0,
  kB = 1u << 1,
  kX = 1u << 2,
  kY = 1u << 3,
  kLeftShoulder = 1u << 4,
  kRightShoulder = 1u << 5,
  kBack = 1u << 6,
  kStart = 1u << 7,
};

class Gamepad : public Device {
 public:
  // The latest state; a disconnected pad reports connected = false (not an error), and the
  // backend reconnects on hot-plug.
  virtual Status Poll(GamepadState* state) = 0;
};

}  // namespace soi::hal
