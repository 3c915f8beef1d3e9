// Spacetime trajectories (Section 5.2): keyframes placed in the navigation space, each with the
// output frame it falls on; the frames between two keys follow a line or a Catmull-Rom spline
// (the key's own choice, so one path mixes both). Trajectory files are JSON:
//
//   {"format": "soi-spacetime-trajectory", "version": 1, "fps": 25,
//    "keys": [{"frame": 0, "u": 0, "v": 0, "time_s": 0.2, "interpolation": "spline"}, ...]}
//
// u, v are camera units of the navigation space (camera c sits at its manifold coordinates;
// `soi spacetime` prints them), time_s the reference camera's clock.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/spacetime/navigation.hpp"

namespace soi::spacetime {

enum class KeyInterpolation { kLinear, kSpline };

struct TrajectoryKey {
  int frame = 0;
  NavPoint point;
  KeyInterpolation interpolation = KeyInterpolation::kSpline;  // toward the next key
};

struct Trajectory {
  double fps = 25;
  std::vector<TrajectoryKey> keys;  // strictly increasing frames
  // One point per output frame, keys.front().frame .. keys.back().frame.
  std::vector<NavPoint> Sample() const;
  Status Validate() const;
};

Result<Trajectory> ParseTrajectory(const std::string& text, const std::string& file);
Result<Trajectory> LoadTrajectory(const std::filesystem::path& path);
std::string TrajectoryToJson(const Trajectory& t);

// The default tour of a capture: a slow-motion sweep across the cameras while time runs at a
// quarter speed, a time freeze sweeping back, then real time at the middle camera.
Trajectory DefaultTrajectory(const NavigationSpace& space, double fps);

}  // namespace soi::spacetime
