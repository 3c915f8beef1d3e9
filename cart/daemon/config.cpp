#include "soi/cart/daemon/config.hpp"

#include <cmath>
#include <numbers>
#include <system_error>

#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/common/config/yaml.hpp"
#include "soi/common/scene/find.hpp"

namespace soi::cart::daemon {

namespace {

using config::Node;
using config::NumberSpec;

std::filesystem::path Resolve(const std::filesystem::path& dir, const std::string& p) {
  if (p.empty()) return {};
  const std::filesystem::path path(p);
  return path.is_absolute() ? path : (dir / path).lexically_normal();
}

// A scene (or fiducial map) file relative to the config's folder, or a built-in one's bare name
// (`office`, `office-survey`), found as soi-sim finds scenes (scene/find.hpp), so the shipped
// examples work from the source tree and installed alike.
std::filesystem::path ResolveScene(const Node& node, const std::filesystem::path& dir,
                                   const std::string& p) {
  const std::filesystem::path path(p);
  std::error_code ec;
  if (p.empty() || path.has_extension() || path.has_parent_path() ||
      std::filesystem::is_regular_file(dir / path, ec))
    return Resolve(dir, p);
  Result<std::filesystem::path> found = scene::FindScene(p, {dir});
  if (!found.ok()) {
    node.Error(found.status().message());
    return {};
  }
  return std::filesystem::absolute(*found);
}

// `{type: ..., ...}`: the type (one of `table`'s), then the backend's own keys through its parser.
template <class Table, class Section>
void ParseDeviceSection(const Node& section, const Table& table, const CartdConfig& top,
                        Section* out) {
  if (!section.defined()) return;
  if (!section.IsMap()) {
    section.ErrorExpected("a map with a `type` field");
    return;
  }
  const Node t = section.Required("type", "the backend name");
  if (!t.defined()) return;
  const std::string type = t.AsString();
  const auto* backend = table.Find(type);
  if (backend == nullptr) {
    std::string list;
    for (const std::string& n : table.Types()) list += (list.empty() ? "" : ", ") + n;
    t.ErrorExpected("one of " + list);
    return;
  }
  out->type = type;
  if (backend->parse) backend->parse(section, top, out);
}

// The backend's checks once the whole config is read.
template <class Table, class Section>
Status ValidateDeviceSection(const Table& table, const Section& section) {
  const auto* backend = table.Find(section.type);
  if (backend == nullptr || !backend->validate) return Status::Ok();
  return backend->validate(section);
}

void ParseCart(const Node& n, CartdConfig* c) {
  if (!n.defined()) return;
  n.ExpectMap({"wheel_diameter_m", "track_width_m", "camera_offset_m", "camera_yaw_deg"});
  c->wheel_diameter_m = n.Number("wheel_diameter_m", NumberSpec::Positive("metres"), 0.165);
  c->track_width_m = n.Number("track_width_m", NumberSpec::Positive("metres"), 0.40);
  const std::vector<double> off =
      n.Numbers("camera_offset_m", NumberSpec::Any("metres"), 3, {0.0, 0.0, 1.6});
  const double yaw = n.Number("camera_yaw_deg", NumberSpec::Range(-180, 180, "degrees"), 0.0);
  if (off.size() == 3) {
    c->T_cart_camera = geom::SE3d(
        geom::SE3d::Quat(Eigen::AngleAxisd(yaw * std::numbers::pi / 180.0, geom::Vec3d::UnitZ())),
        geom::Vec3d(off[0], off[1], off[2]));
  }
}

void ParseCamera(const Node& n, const std::filesystem::path& dir, const CartdConfig& top,
                 const BackendRegistry& backends, CameraSection* cam) {
  ParseDeviceSection(n, backends.cameras, top, cam);
  if (!n.defined() || !n.IsMap()) return;
  cam->model_sigma_px =
      n.Number("model_sigma_px", NumberSpec::NonNegative("pixels"), cam->model_sigma_px);
  if (!n.Has("model")) return;
  // The intrinsics, whatever the backend: a camera spec map (docs/camera-models.md) or the file
  // that holds one (a calibration's camera-MODEL.yaml, the mirror's nominal spec).
  const Node m = n["model"];
  if (!m.IsScalar()) {
    cam->model = camera::ParseCameraSpec(m);
    return;
  }
  cam->model_file = Resolve(dir, n.String("model"));
  Result<camera::CameraSpec> spec = camera::LoadCameraSpec(cam->model_file);
  if (!spec.ok()) {
    m.Error("a camera spec file: " + spec.status().message());
    return;
  }
  cam->model = std::move(spec).value();
}

void ParseSafety(const Node& n, safety::SafetyConfig* s) {
  if (!n.defined()) return;
  n.ExpectMap({"deadman_timeout_s", "max_drive_watchdog_ms", "low_battery_v",
               "battery_hysteresis_v", "run_requires_console_link", "console_link_timeout_s",
               "run_requires_gamepad_deadman"});
  s->deadman_timeout_ns = static_cast<std::int64_t>(
      n.Number("deadman_timeout_s", NumberSpec::Range(0.05, 5, "seconds"), 0.5) * 1e9);
  s->max_drive_watchdog_ms =
      static_cast<int>(n.Integer("max_drive_watchdog_ms", 1, 60000, s->max_drive_watchdog_ms));
  s->low_battery_v = n.Number("low_battery_v", NumberSpec::NonNegative("volts"), s->low_battery_v);
  s->battery_hysteresis_v =
      n.Number("battery_hysteresis_v", NumberSpec::NonNegative("volts"), s->battery_hysteresis_v);
  s->run_requires_console_link = n.Bool("run_requires_console_link", s->run_requires_console_link);
  s->console_link_timeout_ns = static_cast<std::int64_t>(
      n.Number("console_link_timeout_s", NumberSpec::Range(0.1, 60, "seconds"), 1.0) * 1e9);
  s->run_requires_gamepad_deadman =
      n.Bool("run_requires_gamepad_deadman", s->run_requires_gamepad_deadman);
}

void ParseTracking(const Node& n, fiducial::TrackerOptions* t, bool* corner_bearings,
                   bool* map_sigma_from_map) {
  if (!n.defined()) return;
  *map_sigma_from_map = !n.Has("map_sigma_m");
  n.ExpectMap({"patch_size", "full_frame_every", "full_frame_decimation", "bearing_sigma_px",
               "corner_sigma_px", "bearings", "map_sigma_m", "min_decision_margin", "max_range_m"});
  t->patch_size = static_cast<int>(n.Integer("patch_size", 16, 512, t->patch_size));
  t->full_frame_every =
      static_cast<int>(n.Integer("full_frame_every", 0, 100000, t->full_frame_every));
  t->full_frame_decimation =
      n.Number("full_frame_decimation", NumberSpec::Range(1, 8), t->full_frame_decimation);
  t->bearing_sigma_px =
      n.Number("bearing_sigma_px", NumberSpec::Positive("pixels"), t->bearing_sigma_px);
  t->corner_sigma_px =
      n.Number("corner_sigma_px", NumberSpec::Positive("pixels"), t->corner_sigma_px);
  *corner_bearings =
      n.Enum<bool>("bearings", {{"corners", true}, {"centres", false}}, *corner_bearings);
  t->map_sigma_m = n.Number("map_sigma_m", NumberSpec::NonNegative("metres"), t->map_sigma_m);
  t->min_decision_margin = static_cast<float>(
      n.Number("min_decision_margin", NumberSpec::NonNegative(), t->min_decision_margin));
  t->visibility.max_range_m =
      n.Number("max_range_m", NumberSpec::Positive("metres"), t->visibility.max_range_m);
}

void ParseZigzag(const Node& n, coverage::ZigzagOptions* z) {
  if (!n.defined()) return;
  n.ExpectMap({"row_spacing_m", "wall_margin_m", "row_angle_deg", "speed_m_s", "transit_speed_m_s",
               "turn_rate_deg_s", "accel_m_s2"});
  z->row_spacing = n.Number("row_spacing_m", NumberSpec::Range(0.005, 2, "metres"), z->row_spacing);
  z->wall_margin = n.Number("wall_margin_m", NumberSpec::NonNegative("metres"), z->wall_margin);
  if (n.Has("row_angle_deg")) {
    z->row_angle =
        n.Number("row_angle_deg", NumberSpec::Range(-180, 180, "degrees")) * std::numbers::pi / 180;
  }
  z->speed = n.Number("speed_m_s", NumberSpec::Range(0.01, 1.5, "m/s"), z->speed);
  z->transit_speed =
      n.Number("transit_speed_m_s", NumberSpec::Range(0.01, 1.5, "m/s"), z->transit_speed);
  // The plan's turn and acceleration model is also what the path follower is held to.
  z->turn_rate = n.Number("turn_rate_deg_s", NumberSpec::Range(1, 180, "degrees/s"),
                          z->turn_rate * 180 / std::numbers::pi) *
                 std::numbers::pi / 180;
  z->max_accel = n.Number("accel_m_s2", NumberSpec::Range(0.01, 2, "m/s^2"), z->max_accel);
}

void ParseCapture(const Node& n, CaptureSection* c) {
  if (!n.defined()) return;
  n.ExpectMap({"jpeg_quality", "encoder_threads", "queue_frames", "disk_reserve_mb",
               "commit_every_frames", "commit_every_ms", "free_space", "live"});
  c->jpeg_quality = static_cast<int>(n.Integer("jpeg_quality", 1, 100, c->jpeg_quality));
  c->encoder_threads = static_cast<int>(n.Integer("encoder_threads", 1, 16, c->encoder_threads));
  c->queue_frames = static_cast<int>(n.Integer("queue_frames", 1, 256, c->queue_frames));
  c->disk_reserve_mb =
      n.Number("disk_reserve_mb", NumberSpec::NonNegative("MB"), c->disk_reserve_mb);
  c->durability.every_frames = static_cast<std::uint32_t>(
      n.Integer("commit_every_frames", 0, 1000000, c->durability.every_frames));
  c->durability.every_interval =
      std::chrono::milliseconds(n.Integer("commit_every_ms", 0, 3600000, 0));
  c->free_space_from_sim = n.Enum<bool>("free_space", {{"statvfs", false}, {"sim", true}}, false);
  c->live = n.Bool("live", c->live);
}

void ParseLog(const Node& n, LogConfig* log) {
  if (!n.defined()) return;
  n.ExpectMap({"level", "file", "console"});
  log->level = n.String("level", log->level);
  if (!ParseLogLevel(log->level).ok())
    n["level"].ErrorExpected("trace, debug, info, warn, error, critical or off");
  log->file_path = n.String("file", "");
  log->console = n.Bool("console", true);
}

void ParseFiducials(const Node& n, const std::filesystem::path& dir, FiducialsSection* out) {
  if (!n.defined() || !n.ExpectMap({"map", "oracle"})) return;
  if (n.Has("map") == n.Has("oracle")) {
    n.Error("give exactly one of map: FILE (the surveyed map) or oracle: scene");
    return;
  }
  if (n.Has("map")) {
    // A file, or a survey shipped with the built-in scenes (`office-survey`).
    out->map = ResolveScene(n["map"], dir, n.String("map"));
    return;
  }
  // The one oracle there is; the enum check names it when the value is anything else.
  out->oracle_scene = n.Enum<bool>("oracle", {{"scene", true}});
}

Result<CartdConfig> Parse(const config::Document& doc, const std::filesystem::path& file,
                          const BackendRegistry& backends) {
  SOI_RETURN_IF_ERROR(doc.CheckFormatVersion({kCartdConfigFormatVersion}).status());
  const std::filesystem::path dir = file.parent_path();
  const Node root = doc.root();
  root.ExpectMap({"format_version", "name",    "scene",  "fiducials", "data_dir", "clock",   "sim",
                  "control_hz",     "cart",    "drive",  "gpio",      "camera",   "gamepad", "api",
                  "capture",        "preview", "safety", "tracking",  "zigzag",   "teleop",  "log",
                  "console"});
  CartdConfig c;
  c.file = file;
  c.name = root.String("name", "cart");
  c.scene = ResolveScene(root["scene"], dir, root.String("scene"));
  ParseFiducials(root.Required("fiducials",
                               "the fiducial map: {map: FILE} (the building's survey, "
                               "docs/fiducial-map.md) or, as an oracle, {oracle: scene}"),
                 dir, &c.fiducials);
  c.data_dir = Resolve(dir, root.String("data_dir"));
  c.clock = root.Enum<ClockSource>("clock",
                                   {{"steady", ClockSource::kSteady},
                                    {"sim", ClockSource::kSim},
                                    {"lockstep", ClockSource::kLockstep}},
                                   ClockSource::kSteady);
  if (const Node s = root["sim"]; s.defined()) {
    s.ExpectMap({"socket", "reply_timeout_ms"});
    c.sim.socket = s.String("socket");
    c.sim.reply_timeout_ms = static_cast<int>(s.Integer("reply_timeout_ms", 10, 60000, 2000));
  }
  if (c.clock != ClockSource::kSteady && c.sim.socket.empty()) {
    root["clock"].Error("clock: " + root.String("clock") +
                        " needs the simulator's socket in sim.socket");
  }
  c.control_hz = root.Number("control_hz", NumberSpec::Range(10, 1000, "Hz"), 100);
  ParseCart(root["cart"], &c);

  ParseDeviceSection(root.Required("drive", "the motor drive section"), backends.drives, c,
                     &c.drive);
  // The wheels are the cart's, whatever the drive says about them.
  c.drive.zlac8015d.drive.wheel_diameter_m = c.wheel_diameter_m;
  c.drive.zlac8015d.drive.track_width_m = c.track_width_m;

  ParseDeviceSection(root.Required("gpio", "the GPIO section (the e-stop line is mandatory)"),
                     backends.gpio, c, &c.gpio);
  ParseCamera(root.Required("camera", "the camera section"), dir, c, backends, &c.camera);
  // Lockstep waits for the frames the simulator announced; only its own camera link sees them
  // (the V4L2 shim's driver sequence is not the simulator's).
  if (c.clock == ClockSource::kLockstep && c.camera.type != "sim") {
    root["clock"].Error("clock: lockstep needs camera.type sim (the camera is '" + c.camera.type +
                        "')");
  }
  ParseDeviceSection(root["gamepad"], backends.gamepads, c, &c.gamepad);
  if (const Node api = root["api"]; api.defined()) {
    api.ExpectMap({"socket", "rate_limit_hz"});
    c.api.socket = Resolve(dir, api.String("socket", c.api.socket)).string();
    c.api.rate_limit_hz = api.Number("rate_limit_hz", NumberSpec::Range(1, 10000, "Hz"), 200);
  }
  ParseCapture(root["capture"], &c.capture);
  c.preview = capture::ParsePreviewOptions(root["preview"]);
  if (const Node con = root["console"]; con.defined()) {
    c.console = console::ParseConsoleOptions(con);
    for (std::string* path : {&c.console->token_file, &c.console->tls_cert, &c.console->tls_key})
      if (!path->empty()) *path = Resolve(dir, *path).string();
    if (c.console->token_file.empty())
      c.console->token_file = (c.data_dir / "console-token").string();
  }
  ParseSafety(root["safety"], &c.safety);
  ParseTracking(root["tracking"], &c.tracking, &c.corner_bearings, &c.map_sigma_from_map);
  ParseZigzag(root["zigzag"], &c.zigzag);
  if (const Node t = root["teleop"]; t.defined()) {
    t.ExpectMap({"max_speed_m_s", "max_turn_rad_s"});
    c.teleop_max_speed_m_s = t.Number("max_speed_m_s", NumberSpec::Range(0.01, 2, "m/s"), 0.5);
    c.teleop_max_turn_rad_s = t.Number("max_turn_rad_s", NumberSpec::Range(0.01, 5, "rad/s"), 1.0);
  }
  ParseLog(root["log"], &c.log);
  if (c.capture.free_space_from_sim && c.sim.socket.empty()) {
    root["capture"]["free_space"].Error(
        "free_space: sim needs the simulator's socket in sim.socket");
  }

  c.pose_filter.odometry.wheel_diameter_m = c.wheel_diameter_m;
  c.pose_filter.odometry.track_width_m = c.track_width_m;
  c.pose_filter.T_cart_camera = c.T_cart_camera;
  c.safety.max_wheel_rad_s = c.drive.zlac8015d.drive.max_wheel_rad_s;
  SOI_RETURN_IF_ERROR(doc.status());
  // Cross-field checks the YAML accessors cannot make.
  std::string bad;
  auto check = [&](const Status& s) {
    if (!s.ok()) bad += (bad.empty() ? "" : "\n") + file.string() + ": " + s.message();
  };
  check(c.safety.Validate());
  if (c.preview.enabled) check(c.preview.Validate());
  check(c.tracking.Validate());
  check(c.zigzag.Validate());
  check(c.pose_filter.Validate());
  check(ValidateDeviceSection(backends.drives, c.drive));
  check(ValidateDeviceSection(backends.gpio, c.gpio));
  check(ValidateDeviceSection(backends.cameras, c.camera));
  check(ValidateDeviceSection(backends.gamepads, c.gamepad));
  if (c.camera.model) {
    auto model = camera::CreateCameraModel(*c.camera.model);
    if (!model.ok()) check(model.status().WithContext("camera.model"));
    if (c.camera.oracle_intrinsics) {
      check(
          InvalidArgument("camera: give model (the calibration) or intrinsics: oracle, not both"));
    }
  }
  if (!bad.empty()) return InvalidArgument(bad);
  return c;
}

}  // namespace

Result<CartdConfig> LoadCartdConfig(const std::filesystem::path& path,
                                    const BackendRegistry& backends) {
  SOI_ASSIGN_OR_RETURN(config::Document doc, config::Document::LoadFile(path));
  return Parse(doc, std::filesystem::absolute(path), backends);
}

Result<CartdConfig> ParseCartdConfig(const std::string& text, const std::string& name,
                                     const std::filesystem::path& dir,
                                     const BackendRegistry& backends) {
  SOI_ASSIGN_OR_RETURN(config::Document doc, config::Document::LoadString(text, name));
  return Parse(doc, dir / name, backends);
}

}  // namespace soi::cart::daemon
