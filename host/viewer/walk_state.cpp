#include "soi/host/viewer/walk_state.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "soi/host/render/path_file.hpp"

namespace soi::viewer {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double WrapDeg(double a) {
  a = std::fmod(a, 360.0);
  if (a <= -180.0) a += 360.0;
  if (a > 180.0) a -= 360.0;
  return a;
}

bool ParseDouble(std::string_view s, double* out) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*out);
}

std::vector<std::string_view> SplitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return lines;
}

}  // namespace

const char* WalkKeyName(WalkKey key) {
  switch (key) {
    case WalkKey::kForward: return "forward";
    case WalkKey::kBack: return "back";
    case WalkKey::kStrafeLeft: return "left";
    case WalkKey::kStrafeRight: return "right";
    case WalkKey::kTurnLeft: return "turn_left";
    case WalkKey::kTurnRight: return "turn_right";
    case WalkKey::kCount: break;
  }
  return "?";
}

Status WalkOptions::Validate() const {
  if (!(min_speed_m_s > 0) || !(max_speed_m_s >= min_speed_m_s))
    return InvalidArgument("walk options: need 0 < min_speed_m_s <= max_speed_m_s");
  if (!(speed_m_s >= min_speed_m_s && speed_m_s <= max_speed_m_s))
    return InvalidArgument("walk options: speed_m_s must lie in [min_speed_m_s, max_speed_m_s]");
  if (!(speed_factor > 1) || !std::isfinite(speed_factor))
    return InvalidArgument("walk options: speed_factor must be > 1");
  if (!(turn_deg_s >= 0) || !std::isfinite(turn_deg_s))
    return InvalidArgument("walk options: turn_deg_s must be >= 0");
  if (!std::isfinite(look_deg_per_pixel))
    return InvalidArgument("walk options: look_deg_per_pixel must be finite");
  if (!(max_pitch_deg >= 0 && max_pitch_deg < 90))
    return InvalidArgument("walk options: max_pitch_deg must lie in [0, 90)");
  if (!(min_fov_deg > 0 && max_fov_deg >= min_fov_deg && max_fov_deg < 180))
    return InvalidArgument("walk options: need 0 < min_fov_deg <= max_fov_deg < 180");
  if (!(fov_step_deg > 0) || !std::isfinite(fov_step_deg))
    return InvalidArgument("walk options: fov_step_deg must be > 0");
  return Status::Ok();
}

WalkState::WalkState(const ViewerPose& start, const WalkOptions& options, RegionFn inside)
    : options_(options), inside_(std::move(inside)), pose_(start), speed_(options.speed_m_s) {
  if (Status s = options_.Validate(); !s.ok()) throw std::invalid_argument(s.message());
  if (!inside_) throw std::invalid_argument("WalkState: no region");
  if (!std::isfinite(start.x) || !std::isfinite(start.y) || !inside_({start.x, start.y})) {
    throw std::invalid_argument("WalkState: the start (" + std::to_string(start.x) + ", " +
                                std::to_string(start.y) + ") is outside the region");
  }
  pose_.yaw_deg = WrapDeg(std::isfinite(start.yaw_deg) ? start.yaw_deg : 0.0);
  pose_.pitch_deg = std::clamp(std::isfinite(start.pitch_deg) ? start.pitch_deg : 0.0,
                               -options_.max_pitch_deg, options_.max_pitch_deg);
  pose_.fov_deg = std::clamp(std::isfinite(start.fov_deg) ? start.fov_deg : 60.0,
                             options_.min_fov_deg, options_.max_fov_deg);
}

void WalkState::KeyDown(WalkKey key) {
  if (key != WalkKey::kCount) held_[static_cast<int>(key)] = true;
}
void WalkState::KeyUp(WalkKey key) {
  if (key != WalkKey::kCount) held_[static_cast<int>(key)] = false;
}

void WalkState::Drag(double dx_px, double dy_px) {
  if (!std::isfinite(dx_px) || !std::isfinite(dy_px)) return;
  pose_.yaw_deg = WrapDeg(pose_.yaw_deg - dx_px * options_.look_deg_per_pixel);
  pose_.pitch_deg = std::clamp(pose_.pitch_deg - dy_px * options_.look_deg_per_pixel,
                               -options_.max_pitch_deg, options_.max_pitch_deg);
}

void WalkState::Wheel(double notches) {
  if (!std::isfinite(notches)) return;
  pose_.fov_deg = std::clamp(pose_.fov_deg - notches * options_.fov_step_deg, options_.min_fov_deg,
                             options_.max_fov_deg);
}

void WalkState::ChangeSpeed(int steps) {
  speed_ = std::clamp(speed_ * std::pow(options_.speed_factor, steps), options_.min_speed_m_s,
                      options_.max_speed_m_s);
}

void WalkState::SetRecording(bool on) {
  if (on && !recording_) recorded_.push_back({time_s_, pose_});
  recording_ = on;
}

void WalkState::Advance(double dt_s) {
  if (!(dt_s >= 0) || !std::isfinite(dt_s)) return;
  auto held = [&](WalkKey k) { return held_[static_cast<int>(k)] ? 1.0 : 0.0; };
  time_s_ += dt_s;
  pose_.yaw_deg = WrapDeg(pose_.yaw_deg + (held(WalkKey::kTurnLeft) - held(WalkKey::kTurnRight)) *
                                              options_.turn_deg_s * dt_s);
  const double forward = held(WalkKey::kForward) - held(WalkKey::kBack);
  const double left = held(WalkKey::kStrafeLeft) - held(WalkKey::kStrafeRight);
  blocked_ = false;
  const geom::Vec2d before(pose_.x, pose_.y);
  if (forward != 0 || left != 0) {
    const double yaw = pose_.yaw_deg * kDeg;
    geom::Vec2d dir = forward * geom::Vec2d(std::cos(yaw), std::sin(yaw)) +
                      left * geom::Vec2d(-std::sin(yaw), std::cos(yaw));
    const geom::Vec2d step = dir.normalized() * speed_ * dt_s;
    const geom::Vec2d here(pose_.x, pose_.y);
    // Sliding along the boundary, as walking into a wall does, instead of sticking to it.
    const geom::Vec2d candidates[3] = {here + step, here + geom::Vec2d(step.x(), 0),
                                       here + geom::Vec2d(0, step.y())};
    bool moved = false;
    for (int i = 0; i < 3 && !moved; ++i) {
      if (inside_(candidates[i])) {
        pose_.x = candidates[i].x();
        pose_.y = candidates[i].y();
        moved = true;
        blocked_ = i > 0;
      }
    }
    if (!moved) blocked_ = true;
  }
  velocity_ =
      dt_s > 0 ? geom::Vec2d((geom::Vec2d(pose_.x, pose_.y) - before) / dt_s) : geom::Vec2d::Zero();
  if (recording_) recorded_.push_back({time_s_, pose_});
}

Status WritePathCsv(const std::filesystem::path& path, const std::vector<PathSample>& samples) {
  std::vector<render::PathPoint> points;
  points.reserve(samples.size());
  for (const PathSample& s : samples)
    points.push_back({s.pose.x, s.pose.y, s.t_s, s.pose.yaw_deg, s.pose.pitch_deg, s.pose.fov_deg});
  return render::WritePathCsv(path, points);
}

namespace {

// The walk of a path file (render/path_file.hpp): a recorded walk sample by sample (a missing
// heading along travel, `pitch_deg`, `fov_deg`), otherwise the polyline walked at its speed (0.3
// m/s by default) and sampled at `fps`.
Result<std::vector<PathSample>> ToSamples(const render::PathFile& file, const std::string& source,
                                          double fps, double fov_deg, double pitch_deg = 0) {
  const std::vector<render::PathPoint>& pts = file.points;
  if (file.timed()) {
    std::vector<PathSample> out;
    out.reserve(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      double yaw = 0;
      if (pts[i].yaw_deg) {
        yaw = *pts[i].yaw_deg;
      } else if (pts.size() > 1) {
        const std::size_t a = i + 1 < pts.size() ? i : i - 1;
        yaw = std::atan2(pts[a + 1].y - pts[a].y, pts[a + 1].x - pts[a].x) / kDeg;
      }
      out.push_back({*pts[i].t_s,
                     {pts[i].x, pts[i].y, yaw, pts[i].pitch_deg.value_or(pitch_deg),
                      pts[i].fov_deg.value_or(fov_deg)}});
    }
    return out;
  }
  const double speed = file.speed_m_s.value_or(0.3);
  std::vector<geom::Vec2d> points;
  points.reserve(pts.size());
  for (const render::PathPoint& p : pts) points.emplace_back(p.x, p.y);
  // Bounded so a hostile file cannot ask for billions of frames.
  double length = 0;
  for (std::size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  if (length / speed * fps > 1e6) {
    return ParseError(source + ": walk_path: more than a million frames at " + std::to_string(fps) +
                      " fps");
  }
  return SamplePolyline(points, speed, fps, fov_deg, pitch_deg);
}

}  // namespace

Result<std::vector<PathSample>> ParsePathCsv(std::string_view text, const std::string& source) {
  auto file = render::ParsePathCsv(text, source);
  if (!file.ok()) return file.status();
  return ToSamples(*file, source, 30, 60);
}

std::vector<PathSample> SamplePolyline(const std::vector<geom::Vec2d>& points, double speed_m_s,
                                       double fps, double fov_deg, double pitch_deg) {
  std::vector<PathSample> out;
  if (points.empty() || !(speed_m_s > 0) || !(fps > 0)) return out;
  const double step = speed_m_s / fps;
  double yaw = 0;
  if (points.size() > 1) {
    const geom::Vec2d d = points[1] - points[0];
    yaw = std::atan2(d.y(), d.x()) / kDeg;
  }
  out.push_back({0, {points[0].x(), points[0].y(), yaw, pitch_deg, fov_deg}});
  double carried = 0;  // distance walked past the last sample
  for (std::size_t i = 1; i < points.size(); ++i) {
    const geom::Vec2d d = points[i] - points[i - 1];
    const double len = d.norm();
    if (len <= 0) continue;
    yaw = std::atan2(d.y(), d.x()) / kDeg;
    double s = step - carried;
    for (; s <= len + 1e-12; s += step) {
      const geom::Vec2d p = points[i - 1] + d * (s / len);
      out.push_back(
          {static_cast<double>(out.size()) / fps, {p.x(), p.y(), yaw, pitch_deg, fov_deg}});
    }
    carried = len - (s - step);
  }
  return out;
}

Result<std::vector<PathSample>> ParsePathYaml(std::string_view text, const std::string& source,
                                              double fps, double fov_deg) {
  if (!(fps > 0) || !(fov_deg > 0 && fov_deg < 180))
    return InvalidArgument("path " + source + ": fps must be > 0 and fov in (0, 180)");
  auto file = render::ParsePathYaml(text, source);
  if (!file.ok()) return file.status();
  return ToSamples(*file, source, fps, fov_deg);
}

Result<std::vector<PathSample>> ReadPath(const std::filesystem::path& path, double fps,
                                         double fov_deg, double pitch_deg) {
  if (!(fps > 0) || !(fov_deg > 0 && fov_deg < 180) || !(std::abs(pitch_deg) < 90)) {
    return InvalidArgument("path " + path.string() +
                           ": fps must be > 0, fov in (0, 180) and pitch in (-90, 90)");
  }
  auto file = render::ReadPathFile(path);
  if (!file.ok()) return file.status();
  return ToSamples(*file, path.string(), fps, fov_deg, pitch_deg);
}

Result<std::vector<ScriptEvent>> ParseScript(std::string_view text, const std::string& source) {
  std::vector<ScriptEvent> out;
  const std::vector<std::string_view> lines = SplitLines(text);
  for (std::size_t n = 0; n < lines.size(); ++n) {
    std::string line(lines[n].substr(0, lines[n].find('#')));
    std::istringstream in(line);
    std::vector<std::string> words;
    for (std::string w; in >> w;) words.push_back(w);
    if (words.empty()) continue;
    const std::string where = source + ":" + std::to_string(n + 1);
    double frame = 0;
    if (!ParseDouble(words[0], &frame) || frame < 0 || frame > 1e9 || frame != std::floor(frame))
      return ParseError(where + ": expected a frame number >= 0, got '" + words[0] + "'");
    ScriptEvent e;
    e.frame = static_cast<std::int64_t>(frame);
    if (!out.empty() && e.frame < out.back().frame) {
      return ParseError(where + ": frame " + words[0] + " before frame " +
                        std::to_string(out.back().frame));
    }
    const std::string& verb = words.size() > 1 ? words[1] : std::string();
    auto need = [&](std::size_t args) -> Status {
      if (words.size() != args + 2) {
        return ParseError(where + ": '" + verb + "' expects " + std::to_string(args) +
                          " argument(s)");
      }
      return Status::Ok();
    };
    auto number = [&](std::size_t i, double* v) -> Status {
      if (!ParseDouble(words[i], v))
        return ParseError(where + ": expected a number, got '" + words[i] + "'");
      return Status::Ok();
    };
    if (verb == "down" || verb == "up") {
      SOI_RETURN_IF_ERROR(need(1));
      e.kind = verb == "down" ? ScriptEvent::Kind::kKeyDown : ScriptEvent::Kind::kKeyUp;
      e.key = WalkKey::kCount;
      for (int k = 0; k < static_cast<int>(WalkKey::kCount); ++k)
        if (words[2] == WalkKeyName(static_cast<WalkKey>(k))) e.key = static_cast<WalkKey>(k);
      if (e.key == WalkKey::kCount) {
        return ParseError(where + ": unknown key '" + words[2] +
                          "' (forward, back, left, right, turn_left, turn_right)");
      }
    } else if (verb == "drag") {
      SOI_RETURN_IF_ERROR(need(2));
      e.kind = ScriptEvent::Kind::kDrag;
      SOI_RETURN_IF_ERROR(number(2, &e.a));
      SOI_RETURN_IF_ERROR(number(3, &e.b));
    } else if (verb == "wheel" || verb == "speed") {
      SOI_RETURN_IF_ERROR(need(1));
      e.kind = verb == "wheel" ? ScriptEvent::Kind::kWheel : ScriptEvent::Kind::kSpeed;
      SOI_RETURN_IF_ERROR(number(2, &e.a));
      if (e.kind == ScriptEvent::Kind::kSpeed && (std::abs(e.a) > 100 || e.a != std::floor(e.a)))
        return ParseError(where + ": speed steps: expected an integer in [-100, 100]");
    } else if (verb == "record") {
      SOI_RETURN_IF_ERROR(need(1));
      e.kind = ScriptEvent::Kind::kRecord;
      if (words[2] != "on" && words[2] != "off")
        return ParseError(where + ": record: expected on or off, got '" + words[2] + "'");
      e.a = words[2] == "on" ? 1 : 0;
    } else {
      return ParseError(where + ": unknown event '" + verb +
                        "' (down, up, drag, wheel, speed, record)");
    }
    out.push_back(e);
  }
  return out;
}

void ApplyScript(const std::vector<ScriptEvent>& events, std::int64_t frame, WalkState& state) {
  for (const ScriptEvent& e : events) {
    if (e.frame != frame) continue;
    switch (e.kind) {
      case ScriptEvent::Kind::kKeyDown: state.KeyDown(e.key); break;
      case ScriptEvent::Kind::kKeyUp: state.KeyUp(e.key); break;
      case ScriptEvent::Kind::kDrag: state.Drag(e.a, e.b); break;
      case ScriptEvent::Kind::kWheel: state.Wheel(e.a); break;
      case ScriptEvent::Kind::kSpeed: state.ChangeSpeed(static_cast<int>(e.a)); break;
      case ScriptEvent::Kind::kRecord: state.SetRecording(e.a != 0); break;
    }
  }
}

Result<std::vector<ScriptEvent>> LoadScript(const std::filesystem::path& path) {
  std::ifstream f(path);
  if (!f) return NotFound("script " + path.string() + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return ParseScript(ss.str(), path.string());
}

}  // namespace soi::viewer
