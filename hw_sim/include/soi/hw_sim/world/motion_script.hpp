// Scripted motion for soi-sim's benchmark mode (docs/simulator.md "Scripted motion"): the true
// cart pose follows timed planar poses instead of the drive, so a capture run is repeatable and
// its frames can be rendered ahead.
//
// File form, one pose a line ('#' starts a comment, blank lines are skipped):
//
//   # t_s   x_m    y_m   theta_deg
//   0.0     1.0    2.0   0
//   2.5     1.75   2.0   0
//   4.0     1.75   2.0   90
//
// Times strictly increase from >= 0; between lines x, y move linearly and the heading turns the
// short way; before the first line the cart stands at the first pose, after the last at the last.
// `walk` is the scene's walk path at its speed, turning in place at each corner.
//
// Immutable after construction: thread-safe.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::sim {

struct ScriptPose {
  std::int64_t t_ns = 0;
  geom::SE2d pose;
};

class MotionScript {
 public:
  // Yaw rate of the in-place turns at the walk path's corners.
  static constexpr double kWalkTurnRateRadS = 0.6;

  // Errors name "file:line" and the field ("t", "x", "y", "theta") with what was expected.
  static Result<MotionScript> LoadFile(const std::filesystem::path& path);
  static Result<MotionScript> Parse(const std::string& text, const std::string& name);
  // The scene's walk path; kInvalidArgument when the scene has none (or fewer than 2 points).
  static Result<MotionScript> FromWalkPath(const scene::Scene& scene);
  // At least one pose, times strictly increasing.
  static Result<MotionScript> FromPoses(std::vector<ScriptPose> poses, const std::string& name);

  geom::SE2d At(std::int64_t t_ns) const;
  std::int64_t end_ns() const { return poses_.back().t_ns; }
  const std::vector<ScriptPose>& poses() const { return poses_; }
  const std::string& name() const { return name_; }

 private:
  MotionScript() = default;
  std::vector<ScriptPose> poses_;
  std::string name_;
};

}  // namespace soi::sim
