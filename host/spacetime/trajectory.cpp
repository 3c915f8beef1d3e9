#include "soi/host/spacetime/trajectory.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

namespace soi::spacetime {
namespace {

// Camera units and seconds beyond this are no navigation point (and would overflow the
// spline's arithmetic).
constexpr double kMaxCoordinate = 1e6;

NavPoint Lerp(const NavPoint& a, const NavPoint& b, double s) {
  return {a.u + s * (b.u - a.u), a.v + s * (b.v - a.v), a.time_s + s * (b.time_s - a.time_s)};
}

// Cubic Hermite from p1 (frame f1) to p2 (frame f2) with Catmull-Rom tangents measured per
// frame, (p2 - p0) / (f2 - f0) at p1 and (p3 - p1) / (f3 - f1) at p2: the path's velocity is
// continuous across a key even where the segments on either side span different frame counts.
double Hermite(double p0, double p1, double p2, double p3, double f0, double f1, double f2,
               double f3, double s) {
  const double len = f2 - f1;
  const double m1 = f2 > f0 ? (p2 - p0) / (f2 - f0) * len : 0;
  const double m2 = f3 > f1 ? (p3 - p1) / (f3 - f1) * len : 0;
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p1 + (s3 - 2 * s2 + s) * m1 + (-2 * s3 + 3 * s2) * p2 +
         (s3 - s2) * m2;
}

}  // namespace

Status Trajectory::Validate() const {
  if (!(fps > 0 && fps <= 240)) return InvalidArgument("trajectory: fps must be in (0, 240]");
  if (keys.size() < 2) return InvalidArgument("trajectory: at least two keys");
  for (std::size_t k = 1; k < keys.size(); ++k)
    if (keys[k].frame <= keys[k - 1].frame)
      return InvalidArgument(fmt::format("trajectory: keys[{}].frame {} does not follow {}", k,
                                         keys[k].frame, keys[k - 1].frame));
  if (keys.back().frame - keys.front().frame > 1000000)
    return InvalidArgument("trajectory: more than a million frames");
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const NavPoint& p = keys[k].point;
    if (!(std::abs(p.u) <= kMaxCoordinate && std::abs(p.v) <= kMaxCoordinate &&
          std::abs(p.time_s) <= kMaxCoordinate))
      return InvalidArgument(fmt::format("trajectory: keys[{}] lies beyond +-1e6", k));
  }
  return Status::Ok();
}

std::vector<NavPoint> Trajectory::Sample() const {
  std::vector<NavPoint> out;
  for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
    const TrajectoryKey& a = keys[k];
    const TrajectoryKey& b = keys[k + 1];
    const TrajectoryKey& k0 = keys[k > 0 ? k - 1 : k];
    const TrajectoryKey& k3 = keys[k + 2 < keys.size() ? k + 2 : k + 1];
    const NavPoint& p0 = k0.point;
    const NavPoint& p3 = k3.point;
    const double f0 = k0.frame, f1 = a.frame, f2 = b.frame, f3 = k3.frame;
    for (int f = a.frame; f < b.frame; ++f) {
      const double s = static_cast<double>(f - a.frame) / (b.frame - a.frame);
      if (a.interpolation == KeyInterpolation::kLinear) {
        out.push_back(Lerp(a.point, b.point, s));
      } else {
        out.push_back(
            {Hermite(p0.u, a.point.u, b.point.u, p3.u, f0, f1, f2, f3, s),
             Hermite(p0.v, a.point.v, b.point.v, p3.v, f0, f1, f2, f3, s),
             Hermite(p0.time_s, a.point.time_s, b.point.time_s, p3.time_s, f0, f1, f2, f3, s)});
      }
    }
  }
  out.push_back(keys.back().point);
  return out;
}

Result<Trajectory> ParseTrajectory(const std::string& text, const std::string& file) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return ParseError(file + ": not a JSON object");
  if (!j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != "soi-spacetime-trajectory")
    return ParseError(file + ": field 'format': expected \"soi-spacetime-trajectory\"");
  Trajectory t;
  if (j.contains("fps")) {
    if (!j["fps"].is_number()) return ParseError(file + ": field 'fps': expected a number");
    t.fps = j["fps"].get<double>();
  }
  if (!j.contains("keys") || !j["keys"].is_array() || j["keys"].size() > 100000)
    return ParseError(file + ": field 'keys': expected a list of at most 100000 keys");
  for (std::size_t k = 0; k < j["keys"].size(); ++k) {
    const nlohmann::json& e = j["keys"][k];
    const std::string f = fmt::format("{}: keys[{}]", file, k);
    if (!e.is_object()) return ParseError(f + ": expected an object");
    TrajectoryKey key;
    if (!e.contains("frame") || !e["frame"].is_number_integer())
      return ParseError(f + ".frame: expected an integer");
    const auto frame = e["frame"].get<std::int64_t>();
    if (frame < 0 || frame > std::numeric_limits<int>::max() / 2)
      return ParseError(f + ".frame: out of range");
    key.frame = static_cast<int>(frame);
    for (const auto& [name, dst] : {std::pair{"u", &key.point.u}, std::pair{"v", &key.point.v},
                                    std::pair{"time_s", &key.point.time_s}}) {
      if (!e.contains(name)) {
        if (std::string(name) == "v") continue;
        return ParseError(f + "." + name + ": missing");
      }
      if (!e[name].is_number() || !(std::abs(e[name].get<double>()) <= kMaxCoordinate))
        return ParseError(f + "." + name + ": expected a number within +-1e6");
      *dst = e[name].get<double>();
    }
    if (e.contains("interpolation") && !e["interpolation"].is_string())
      return ParseError(f + ".interpolation: expected \"linear\" or \"spline\"");
    const std::string in =
        e.contains("interpolation") ? e["interpolation"].get<std::string>() : "spline";
    if (in == "linear") {
      key.interpolation = KeyInterpolation::kLinear;
    } else if (in != "spline") {
      return ParseError(f + ".interpolation: expected \"linear\" or \"spline\", got \"" + in +
                        "\"");
    }
    t.keys.push_back(key);
  }
  SOI_RETURN_IF_ERROR(t.Validate().WithContext(file));
  return t;
}

Result<Trajectory> LoadTrajectory(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return NotFound(path.string() + ": cannot open the trajectory file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseTrajectory(ss.str(), path.string());
}

std::string TrajectoryToJson(const Trajectory& t) {
  nlohmann::json j = {{"format", "soi-spacetime-trajectory"},
                      {"version", 1},
                      {"fps", t.fps},
                      {"keys", nlohmann::json::array()}};
  for (const TrajectoryKey& k : t.keys)
    j["keys"].push_back(
        {{"frame", k.frame},
         {"u", k.point.u},
         {"v", k.point.v},
         {"time_s", k.point.time_s},
         {"interpolation", k.interpolation == KeyInterpolation::kLinear ? "linear" : "spline"}});
  return j.dump(2) + "\n";
}

Trajectory DefaultTrajectory(const NavigationSpace& space, double fps) {
  double umin = 1e300, umax = -1e300, vmid = 0;
  int cams = 0;
  for (nav::SampleId id = 0; id < space.frame_count(); ++id)
    cams = std::max(cams, space.frame(id).camera + 1);
  for (int c = 0; c < cams; ++c) {
    umin = std::min(umin, space.camera_coords(c).x());
    umax = std::max(umax, space.camera_coords(c).x());
    vmid += space.camera_coords(c).y() / cams;
  }
  // Inside the hull: a little in from the outer cameras and the first and last common frames.
  const double mu = 0.1 * (umax - umin), t0 = space.common_begin_s() + 0.5 / fps,
               t1 = space.common_end_s() - 0.5 / fps, span = std::max(0.0, t1 - t0);
  Trajectory t;
  t.fps = fps;
  const int sweep = static_cast<int>(std::lround(span * 0.4 * 4 * fps));  // quarter speed
  const double ts = t0 + 0.4 * span;
  t.keys = {{0, {umin + mu, vmid, t0}, KeyInterpolation::kLinear},
            {sweep, {umax - mu, vmid, ts}, KeyInterpolation::kSpline},
            {sweep + static_cast<int>(2 * fps), {umin + mu, vmid, ts}, KeyInterpolation::kLinear},
            {sweep + static_cast<int>(2.5 * fps),
             {0.5 * (umin + umax), vmid, ts},
             KeyInterpolation::kLinear},
            {sweep + static_cast<int>(2.5 * fps) + static_cast<int>((t1 - ts) * fps),
             {0.5 * (umin + umax), vmid, t1},
             KeyInterpolation::kLinear}};
  // Short captures: drop keys that no longer follow their predecessor.
  std::vector<TrajectoryKey> keys;
  for (const TrajectoryKey& k : t.keys)
    if (keys.empty() || k.frame > keys.back().frame) keys.push_back(k);
  t.keys = keys;
  return t;
}

}  // namespace soi::spacetime
