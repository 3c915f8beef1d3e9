#include "soi/cart/daemon/backends.hpp"

#include <algorithm>
#include <chrono>

#include "soi/cart/backends/sim/sim_camera_source.hpp"
#include "soi/cart/backends/sim/sim_gamepad_client.hpp"
#include "soi/cart/backends/sim/sim_gpio_client.hpp"
#include "soi/cart/camera/options.hpp"
#include "soi/cart/daemon/config.hpp"
#include "soi/cart/drive/zlac8015d_drive.hpp"
#include "soi/cart/gamepad/usb_gamepad.hpp"
#include "soi/cart/gpio/gpiod_lines.hpp"

namespace soi::cart::daemon {

template <class Device, class Section>
void BackendTable<Device, Section>::Add(Entry entry) {
  auto it = std::find_if(entries_.begin(), entries_.end(),
                         [&](const Entry& e) { return e.type == entry.type; });
  if (it != entries_.end()) {
    *it = std::move(entry);
  } else {
    entries_.push_back(std::move(entry));
  }
}

template <class Device, class Section>
const typename BackendTable<Device, Section>::Entry* BackendTable<Device, Section>::Find(
    std::string_view type) const {
  for (const Entry& e : entries_) {
    if (e.type == type) return &e;
  }
  return nullptr;
}

template <class Device, class Section>
std::vector<std::string> BackendTable<Device, Section>::Types() const {
  std::vector<std::string> out;
  for (const Entry& e : entries_) out.push_back(e.type);
  return out;
}

template class BackendTable<hal::MotorDrive, DriveSection>;
template class BackendTable<hal::GpioLines, GpioSection>;
template class BackendTable<hal::CameraSource, CameraSection>;
template class BackendTable<hal::Gamepad, GamepadSection>;

namespace {

// The stream keys every camera backend shares, as the format it asks the device for.
hal::FrameFormat WantedFormat(const cameras::StreamOptions& o) {
  return {o.width, o.height, o.pixel_format, o.fps};
}

BackendRegistry MakeBuiltin() {
  BackendRegistry r;
  r.drives.Add({"zlac8015d",
                [](const config::Node& n, const CartdConfig&, DriveSection* s) {
                  s->zlac8015d = drive::ParseZlac8015dOptions(n);
                },
                nullptr,
                [](const CartdConfig& c, Clock& clock) -> Result<std::unique_ptr<hal::MotorDrive>> {
                  return std::unique_ptr<hal::MotorDrive>(
                      std::make_unique<drive::Zlac8015dDrive>(c.drive.zlac8015d, clock));
                }});

  r.gpio.Add({"gpiod",
              [](const config::Node& n, const CartdConfig&, GpioSection* s) {
                s->gpiod = gpio::ParseGpiodOptions(n);
              },
              [](const GpioSection& s) { return s.gpiod.Validate(); },
              [](const CartdConfig& c, Clock& clock) {
                return gpio::CreateGpiodLines(c.gpio.gpiod, clock);
              }});
  r.gpio.Add({"sim",
              [](const config::Node& n, const CartdConfig&, GpioSection* s) {
                s->sim = sim::ParseSimDeviceOptions(n);
              },
              nullptr,
              [](const CartdConfig& c, Clock& clock) -> Result<std::unique_ptr<hal::GpioLines>> {
                return std::unique_ptr<hal::GpioLines>(
                    std::make_unique<sim::SimGpioClient>(c.gpio.sim, clock));
              }});

  r.cameras.Add({"v4l2",
                 [](const config::Node& n, const CartdConfig&, CameraSection* s) {
                   s->v4l2 = cameras::ParseV4l2Options(n);
                   s->format = WantedFormat(s->v4l2);
                 },
                 nullptr,
                 [](const CartdConfig& c, Clock& clock) {
                   return cameras::MakeV4l2Camera(c.camera.v4l2, clock);
                 }});
  r.cameras.Add({"libcamera",
                 [](const config::Node& n, const CartdConfig&, CameraSection* s) {
                   s->libcamera = cameras::ParseLibcameraOptions(n);
                   s->format = WantedFormat(s->libcamera);
                 },
                 nullptr,
                 [](const CartdConfig& c, Clock& clock) {
                   return cameras::MakeLibcameraCamera(c.camera.libcamera, clock);
                 }});
  r.cameras.Add({"sim",
                 [](const config::Node& n, const CartdConfig& top, CameraSection* s) {
                   n.ExpectMap({"type", "pixel_format", "model", "model_sigma_px", "intrinsics"});
                   s->format.pixel_format = n.Enum<hal::PixelFormat>(
                       "pixel_format",
                       {{"gray8", hal::PixelFormat::kGray8}, {"rgb24", hal::PixelFormat::kRgb24}},
                       hal::PixelFormat::kGray8);
                   if (top.sim.socket.empty())
                     n.Error("a `sim` camera needs the top-level sim.socket");
                   // The simulator's true camera as the intrinsics: an oracle, named as one.
                   s->oracle_intrinsics =
                       n.Enum<bool>("intrinsics", {{"none", false}, {"oracle", true}}, false);
                 },
                 nullptr,
                 [](const CartdConfig& c, Clock&) -> Result<std::unique_ptr<hal::CameraSource>> {
                   return std::unique_ptr<hal::CameraSource>(std::make_unique<sim::SimCameraSource>(
                       c.sim.socket, std::chrono::milliseconds(c.sim.reply_timeout_ms),
                       c.camera.oracle_intrinsics));
                 }});

  r.gamepads.Add(
      {"none",
       [](const config::Node& n, const CartdConfig&, GamepadSection*) { n.ExpectMap({"type"}); },
       nullptr,
       [](const CartdConfig&, Clock&) -> Result<std::unique_ptr<hal::Gamepad>> {
         return std::unique_ptr<hal::Gamepad>();
       }});
  r.gamepads.Add({"usb",
                  [](const config::Node& n, const CartdConfig&, GamepadSection* s) {
                    s->usb = gamepad::ParseUsbGamepadOptions(n);
                  },
                  [](const GamepadSection& s) { return s.usb.Validate(); },
                  [](const CartdConfig& c, Clock& clock) {
                    return gamepad::CreateUsbGamepad(c.gamepad.usb, clock);
                  }});
  r.gamepads.Add({"sim",
                  [](const config::Node& n, const CartdConfig&, GamepadSection* s) {
                    s->sim = sim::ParseSimDeviceOptions(n);
                  },
                  nullptr,
                  [](const CartdConfig& c, Clock& clock) -> Result<std::unique_ptr<hal::Gamepad>> {
                    return std::unique_ptr<hal::Gamepad>(
                        std::make_unique<sim::SimGamepadClient>(c.gamepad.sim, clock));
                  }});
  return r;
}

}  // namespace

const BackendRegistry& BackendRegistry::Builtin() {
  static const BackendRegistry registry = MakeBuiltin();
  return registry;
}

}  // namespace soi::cart::daemon
