// soi-cartd's configuration: one YAML file (docs/cartd.md has every field), validated as a
// whole before anything starts, with errors that name file:line:column and the field:
//
//   cart.yaml:12:11: drive.baud: expected one of 9600, 19200, 38400, 57600, 115200, got 11520
//
// Backends are chosen by each device section's `type`; each backend parses its own section
// (its Parse*Options), so this file only dispatches. Relative paths are relative to the file.
// Plain values; thread-compatible.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "soi/cart/backends/sim/sim_gpio_client.hpp"
#include "soi/cart/camera/options.hpp"
#include "soi/cart/capture/preview.hpp"
#include "soi/cart/console/console_options.hpp"
#include "soi/cart/daemon/backends.hpp"
#include "soi/cart/drive/zlac8015d_drive.hpp"
#include "soi/cart/gamepad/usb_gamepad.hpp"
#include "soi/cart/gpio/gpiod_lines.hpp"
#include "soi/cart/safety/supervisor.hpp"
#include "soi/cart/tracking/pose_filter.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/log.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"
#include "soi/common/dataset/writer.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/hal/camera_source.hpp"

namespace soi::cart::daemon {

inline constexpr int kCartdConfigFormatVersion = 1;

// Where the cart's clock comes from. kSim: the simulator's time, as a real cart's clock would be
// its own; the simulator's logs, which only score, are stamped in the same time. kLockstep: a
// lockstep simulator's time, which the daemon moves itself (LockstepClock, lockstep_clock.hpp).
enum class ClockSource { kSteady, kSim, kLockstep };

struct SimSection {
  std::string socket;  // soi-sim's --control socket (clock: sim, and every `type: sim` device)
  int reply_timeout_ms = 2000;
};

struct DriveSection {
  std::string type = "zlac8015d";
  drive::Zlac8015dOptions zlac8015d;
};

struct GpioSection {
  std::string type = "gpiod";  // gpiod | sim
  gpio::GpiodOptions gpiod;
  sim::SimDeviceOptions sim;
};

struct CameraSection {
  std::string type = "v4l2";  // v4l2 | libcamera | sim
  cameras::V4l2Options v4l2;
  cameras::LibcameraOptions libcamera;
  hal::FrameFormat format;  // what the daemon asks the backend for (its parser fills it)
  // `model`: the camera's intrinsics, from a calibration (`soi calibrate intrinsics`) or the
  // mirror's nominal spec: a spec map, or a file holding one (`model_file`, else empty). Without
  // it the daemon takes what the camera itself states (CameraSource::StatedIntrinsics), and
  // refuses a camera that states none; no real camera does, and a `sim` camera only as an
  // oracle (`intrinsics: oracle`, the spec the simulator renders with).
  std::optional<camera::CameraSpec> model;
  std::filesystem::path model_file;
  // `model_sigma_px`: how far `model` may be off (1 sigma, pixels): about the calibration's RMS,
  // several pixels for a nominal spec. The tracker widens its bearings' noise by it.
  double model_sigma_px = 0.3;
  bool oracle_intrinsics = false;  // sim: `intrinsics: oracle`
};

struct GamepadSection {
  std::string type = "none";  // none | usb | sim
  gamepad::UsbGamepadOptions usb;
  sim::SimDeviceOptions sim;
};

struct ApiSection {
  std::string socket = "/run/soi-cartd/api.sock";
  double rate_limit_hz = 200;
};

struct CaptureSection {
  int jpeg_quality = 90;
  int encoder_threads = 1;
  int queue_frames = 8;
  double disk_reserve_mb = 512;
  dataset::DurabilityPolicy durability;
  // Where the free space of data_dir comes from: statvfs, or the simulator's disk state (which
  // `failure disk full` sets), for hil tests and the demo.
  bool free_space_from_sim = false;
  // Stream the camera while no run records (`capture.live`): the live pose and the preview keep
  // working while the operator drives by hand. Frames are analyzed and previewed, never written.
  bool live = true;
};

// `fiducials:` where the live fiducial map comes from. A real cart has the building's surveyed
// map (`{map: FILE}`, docs/fiducial-map.md), which is also what goes into each dataset as the
// bundle adjustment's prior. `{oracle: scene}` tracks against the scene file's exact tag poses:
// an oracle no real cart has, for ablations that measure what the survey's error costs.
struct FiducialsSection {
  std::filesystem::path map;
  bool oracle_scene = false;
};

struct CartdConfig {
  std::filesystem::path file;
  std::string name = "cart";
  std::filesystem::path scene;  // floor plan and walkable region (its tags only as an oracle)
  FiducialsSection fiducials;
  std::filesystem::path data_dir;  // one dataset folder per run below it
  ClockSource clock = ClockSource::kSteady;
  SimSection sim;
  double control_hz = 100;
  // Cart geometry: wheels and the camera's mounting on the cart.
  double wheel_diameter_m = 0.165;
  double track_width_m = 0.40;
  geom::SE3d T_cart_camera = geom::SE3d::Translation({0, 0, 1.6});

  DriveSection drive;
  GpioSection gpio;
  CameraSection camera;
  GamepadSection gamepad;
  ApiSection api;
  CaptureSection capture;
  capture::PreviewOptions preview;  // `preview:` (cart/capture/preview.hpp)
  // `console:` (docs/console.md): the browser console's server, on when the section is there.
  // Relative paths resolve against the config's folder; an empty token_file becomes
  // <data_dir>/console-token.
  std::optional<console::ConsoleOptions> console;
  safety::SafetyConfig safety;
  fiducial::TrackerOptions tracking;
  // `tracking.bearings`: corners (default: a tag's four corners, so one tag gives a fix) or
  // centres (one bearing a tag; a fix needs two tags).
  bool corner_bearings = true;
  // `tracking.map_sigma_m` absent: the bearings carry the fiducial map's own stated sigma (a
  // survey's sigma_position_m; 0 for the scene's exact tags).
  bool map_sigma_from_map = true;
  tracking::PoseFilterOptions pose_filter;
  coverage::ZigzagOptions zigzag;
  double teleop_max_speed_m_s = 0.5;
  double teleop_max_turn_rad_s = 1.0;
  LogConfig log;
};

// Loads and validates `path`; every problem found is in the error, one per line. Device
// sections are read by the backends of `backends` (backends.hpp).
Result<CartdConfig> LoadCartdConfig(const std::filesystem::path& path,
                                    const BackendRegistry& backends = BackendRegistry::Builtin());
// The same from text (tests); `name` stands for the file in messages, `dir` resolves paths.
Result<CartdConfig> ParseCartdConfig(const std::string& text, const std::string& name,
                                     const std::filesystem::path& dir,
                                     const BackendRegistry& backends = BackendRegistry::Builtin());

}  // namespace soi::cart::daemon
