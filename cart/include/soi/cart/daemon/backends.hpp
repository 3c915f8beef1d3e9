// The device backends soi-cartd knows, by device kind and `type` name: how each reads its part
// of the config section, what it checks once the whole config is read, and how it makes the
// device. The config parser (config.cpp) and the daemon (cartd.cpp) both go through it, so a
// backend is added in one place; an unknown type is refused naming the known ones. Tests add
// fake backends to a copy of the built-in registry and name them in a config, as ros2_control
// chooses a mock component by configuration.
//
// Thread-safety: fill a registry before use; lookups are const and thread-safe.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/hal/camera_source.hpp"
#include "soi/common/hal/gamepad.hpp"
#include "soi/common/hal/gpio_lines.hpp"
#include "soi/common/hal/motor_drive.hpp"

namespace soi::cart::daemon {

struct CartdConfig;
struct DriveSection;
struct GpioSection;
struct CameraSection;
struct GamepadSection;

template <class Device, class Section>
struct Backend {
  std::string type;
  // Reads the backend's keys of `section` (the node also holds `type`) into `out`; problems
  // are recorded on the node's document. `top` is the config read so far (its sim section).
  std::function<void(const config::Node& section, const CartdConfig& top, Section* out)> parse;
  // Checks that need the whole config; null: none. Errors name the field.
  std::function<Status(const Section& section)> validate;
  // Makes the device from the parsed config (nothing is opened yet). A null device means
  // "none" (only the gamepad may be absent).
  std::function<Result<std::unique_ptr<Device>>(const CartdConfig& config, Clock& clock)> make;
};

template <class Device, class Section>
class BackendTable {
 public:
  using Entry = Backend<Device, Section>;
  // Adds or replaces the entry of `entry.type`.
  void Add(Entry entry);
  const Entry* Find(std::string_view type) const;
  std::vector<std::string> Types() const;

 private:
  std::vector<Entry> entries_;
};

struct BackendRegistry {
  BackendTable<hal::MotorDrive, DriveSection> drives;
  BackendTable<hal::GpioLines, GpioSection> gpio;
  BackendTable<hal::CameraSource, CameraSection> cameras;
  BackendTable<hal::Gamepad, GamepadSection> gamepads;

  // Every backend of this build: drives zlac8015d; gpio gpiod, sim; cameras v4l2, libcamera,
  // sim; gamepads none, usb, sim. (A backend whose library is not built here is still listed:
  // making it says what is missing.)
  static const BackendRegistry& Builtin();
};

}  // namespace soi::cart::daemon
