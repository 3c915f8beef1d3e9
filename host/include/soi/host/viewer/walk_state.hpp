// The walkthrough viewer's state machine (vis2002 section 7: the user walks through the captured
// region and novel views are reconstructed around the viewer): input events become camera motion,
// field of view and a recorded path. Pure: no window, no clock, no renderer, so the shell and the
// tests drive it alike. Also the path files (`soi walk --record` writes, `--path` reads) and the
// scripted input of `soi walk --script`.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::viewer {

// Where the viewer stands and looks: planar position (metres, world frame), heading (degrees,
// counter-clockwise from +x), pitch (degrees, up positive) and horizontal field of view.
struct ViewerPose {
  double x = 0, y = 0;
  double yaw_deg = 0, pitch_deg = 0;
  double fov_deg = 60;
};

// One sample of a walked path; `t_s` from the start of the walk.
struct PathSample {
  double t_s = 0;
  ViewerPose pose;
};

enum class WalkKey : std::uint8_t {
  kForward,
  kBack,
  kStrafeLeft,
  kStrafeRight,
  kTurnLeft,
  kTurnRight,
  kCount,
};
// "forward", "back", "left", "right", "turn_left", "turn_right".
const char* WalkKeyName(WalkKey key);

struct WalkOptions {
  double speed_m_s = 0.5;
  double min_speed_m_s = 0.05, max_speed_m_s = 5.0;
  double speed_factor = 1.25;  // one speed step multiplies or divides by this
  double turn_deg_s = 60;
  double look_deg_per_pixel = 0.2;  // mouse drag
  double max_pitch_deg = 60;
  double min_fov_deg = 20, max_fov_deg = 120;
  double fov_step_deg = 5;  // one mouse-wheel notch
  // Ok, or InvalidArgument naming the field.
  Status Validate() const;
};

// Not thread-safe (one owner, the shell's loop or a test).
class WalkState {
 public:
  // Whether a planar position is one the viewer may occupy (the walkable region and the capture
  // hull); moves that would leave it slide along it or stop.
  using RegionFn = std::function<bool(const geom::Vec2d&)>;

  // Throws std::invalid_argument on invalid options or a start outside the region.
  WalkState(const ViewerPose& start, const WalkOptions& options, RegionFn inside);

  void KeyDown(WalkKey key);
  void KeyUp(WalkKey key);
  // Drag by (dx, dy) pixels: right turns right, down looks down.
  void Drag(double dx_px, double dy_px);
  // Wheel notches: up (positive) narrows the field of view (zooms in).
  void Wheel(double notches);
  // Speed steps: positive faster, negative slower, clamped to the options' range.
  void ChangeSpeed(int steps);
  void SetRecording(bool on);

  // Advances time by dt_s (>= 0): moves with the keys held and, while recording, appends the
  // pose at the new time.
  void Advance(double dt_s);

  const ViewerPose& pose() const { return pose_; }
  double time_s() const { return time_s_; }
  double speed_m_s() const { return speed_; }
  bool recording() const { return recording_; }
  // The last Advance wanted to move and the region stopped some of it.
  bool blocked() const { return blocked_; }
  // Where the last Advance moved the viewer, per second (m/s; zero when it stood or dt was 0):
  // what the prefetcher predicts from.
  const geom::Vec2d& velocity() const { return velocity_; }
  const std::vector<PathSample>& recorded() const { return recorded_; }

 private:
  WalkOptions options_;
  RegionFn inside_;
  ViewerPose pose_;
  double time_s_ = 0;
  double speed_;
  bool recording_ = false;
  bool blocked_ = false;
  geom::Vec2d velocity_ = geom::Vec2d::Zero();
  bool held_[static_cast<int>(WalkKey::kCount)] = {};
  std::vector<PathSample> recorded_;
};

// Path files: the format of render/path_file.hpp (docs/reconstruction.md, "Path files"), shared
// with `soi render --path`. --record writes the CSV t_s,x,y,yaw_deg,pitch_deg,fov_deg. A file
// with times is walked sample by sample; one without (x,y CSV, YAML points, a scene's
// walk_path) is walked along its polyline at its speed (0.3 m/s by default), sampled at `fps`,
// heading along travel, with `fov_deg` (30 fps and 60 degrees for ParsePathCsv). A sample whose
// file gives no pitch gets `pitch_deg` (0 unless the caller says otherwise).
Status WritePathCsv(const std::filesystem::path& path, const std::vector<PathSample>& samples);
// `source` names the text in messages (line and field).
Result<std::vector<PathSample>> ParsePathCsv(std::string_view text, const std::string& source);
Result<std::vector<PathSample>> ParsePathYaml(std::string_view text, const std::string& source,
                                              double fps, double fov_deg);
// By extension: .csv, .yaml / .yml.
Result<std::vector<PathSample>> ReadPath(const std::filesystem::path& path, double fps,
                                         double fov_deg, double pitch_deg = 0);
// Samples a polyline at `fps` walking at `speed_m_s`, heading along each segment.
std::vector<PathSample> SamplePolyline(const std::vector<geom::Vec2d>& points, double speed_m_s,
                                       double fps, double fov_deg, double pitch_deg = 0);

// Scripted input for `soi walk --script`: one event per line, `FRAME EVENT ARGS`, `#` comments:
//   12 down forward        (key held from frame 12; keys: WalkKeyName)
//   40 up forward
//   5 drag 30 -10          (mouse drag, pixels)
//   7 wheel 2              (wheel notches)
//   9 speed 1              (speed steps)
//   3 record on|off
// Frames non-decreasing.
struct ScriptEvent {
  enum class Kind : std::uint8_t { kKeyDown, kKeyUp, kDrag, kWheel, kSpeed, kRecord };
  std::int64_t frame = 0;
  Kind kind = Kind::kKeyDown;
  WalkKey key = WalkKey::kForward;
  double a = 0, b = 0;  // drag dx dy; wheel notches; speed steps; record 1/0
};
Result<std::vector<ScriptEvent>> ParseScript(std::string_view text, const std::string& source);
// The same from a file (kNotFound naming it when it cannot be opened).
Result<std::vector<ScriptEvent>> LoadScript(const std::filesystem::path& path);
// Applies the events of `frame` to `state`.
void ApplyScript(const std::vector<ScriptEvent>& events, std::int64_t frame, WalkState& state);

}  // namespace soi::viewer
