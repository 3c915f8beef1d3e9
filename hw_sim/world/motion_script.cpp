#include "soi/hw_sim/world/motion_script.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace soi::sim {

namespace {}  // namespace

Result<MotionScript> MotionScript::FromPoses(std::vector<ScriptPose> poses,
                                             const std::string& name) {
  if (poses.empty()) return InvalidArgument(name + ": no poses");
  for (std::size_t i = 1; i < poses.size(); ++i) {
    if (poses[i].t_ns <= poses[i - 1].t_ns) {
      return InvalidArgument(name + ": pose " + std::to_string(i + 1) +
                             ": times must strictly increase");
    }
  }
  MotionScript s;
  s.poses_ = std::move(poses);
  s.name_ = name;
  return s;
}

Result<MotionScript> MotionScript::Parse(const std::string& text, const std::string& name) {
  std::vector<ScriptPose> poses;
  std::istringstream in(text);
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string word; words >> word;) w.push_back(word);
    if (w.empty()) continue;
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    if (w.size() != 4) {
      return InvalidArgument(where + "expected 4 fields 't x y theta_deg', got " +
                             std::to_string(w.size()));
    }
    static constexpr const char* kFields[4] = {"t", "x", "y", "theta"};
    double v[4];
    for (int i = 0; i < 4; ++i) {
      const std::string& word = w[static_cast<std::size_t>(i)];
      const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), v[i]);
      if (ec != std::errc() || end != word.data() + word.size() || !std::isfinite(v[i]))
        return InvalidArgument(where + kFields[i] + ": expected a number, got '" + word + "'");
    }
    if (v[0] < 0 || v[0] > 1e6)
      return InvalidArgument(where + "t: expected seconds in [0, 1e6], got '" + w[0] + "'");
    const auto t_ns = static_cast<std::int64_t>(std::llround(v[0] * 1e9));
    if (!poses.empty() && t_ns <= poses.back().t_ns)
      return InvalidArgument(where + "t: " + w[0] + " s is not after the previous line's time");
    poses.push_back({t_ns, {v[1], v[2], v[3] * std::numbers::pi / 180.0}});
  }
  if (poses.empty()) return InvalidArgument(name + ": no poses (expected lines 't x y theta_deg')");
  return FromPoses(std::move(poses), name);
}

Result<MotionScript> MotionScript::LoadFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return NotFound("script '" + path.string() + "': cannot be read");
  std::stringstream buf;
  buf << in.rdbuf();
  return Parse(buf.str(), path.string());
}

Result<MotionScript> MotionScript::FromWalkPath(const scene::Scene& scene) {
  if (!scene.walk_path || scene.walk_path->points.size() < 2)
    return InvalidArgument("scene '" + scene.name + "': no walk path of 2 or more points");
  const auto& pts = scene.walk_path->points;
  const double speed = scene.walk_path->speed;
  if (!(speed > 0)) return InvalidArgument("scene '" + scene.name + "': walk path speed <= 0");
  std::vector<ScriptPose> poses;
  double t = 0;
  double heading = std::atan2(pts[1].y() - pts[0].y(), pts[1].x() - pts[0].x());
  poses.push_back({0, {pts[0].x(), pts[0].y(), heading}});
  auto push = [&](double x, double y, double th) {
    const auto t_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    if (t_ns > poses.back().t_ns) poses.push_back({t_ns, {x, y, th}});
  };
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const geom::Vec2d a = pts[i - 1], b = pts[i];
    const double want = std::atan2(b.y() - a.y(), b.x() - a.x());
    const double turn = geom::WrapAngle(want - heading);
    if (std::abs(turn) > 1e-9) {
      t += std::abs(turn) / kWalkTurnRateRadS;
      heading += turn;
      push(a.x(), a.y(), heading);
    }
    t += (b - a).norm() / speed;
    push(b.x(), b.y(), heading);
  }
  return FromPoses(std::move(poses), scene.name + " walk path");
}

geom::SE2d MotionScript::At(std::int64_t t_ns) const {
  if (t_ns <= poses_.front().t_ns) return poses_.front().pose;
  if (t_ns >= poses_.back().t_ns) return poses_.back().pose;
  const auto it = std::upper_bound(poses_.begin(), poses_.end(), t_ns,
                                   [](std::int64_t t, const ScriptPose& p) { return t < p.t_ns; });
  const ScriptPose& b = *it;
  const ScriptPose& a = *std::prev(it);
  const double u = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return {a.pose.x + u * (b.pose.x - a.pose.x), a.pose.y + u * (b.pose.y - a.pose.y),
          a.pose.theta + u * geom::WrapAngle(b.pose.theta - a.pose.theta)};
}

}  // namespace soi::sim
