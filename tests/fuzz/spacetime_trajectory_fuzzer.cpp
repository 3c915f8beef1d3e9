// Fuzzes the spacetime trajectory file (`soi spacetime --trajectory`): whatever ParseTrajectory
// accepts must be a valid trajectory (two or more keys at increasing frames, finite points, a
// rate in (0, 240]) whose samples are finite and pass through its keys, and must read back the
// same from its own JSON; whatever it refuses must say so, naming the file.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "soi/host/spacetime/trajectory.hpp"

namespace {

bool Finite(const soi::spacetime::NavPoint& p) {
  return std::isfinite(p.u) && std::isfinite(p.v) && std::isfinite(p.time_s);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace st = soi::spacetime;
  const std::string text = size > 0 ? std::string(reinterpret_cast<const char*>(data), size) : "";
  const soi::Result<st::Trajectory> t = st::ParseTrajectory(text, "fuzz.json");
  if (!t.ok()) {
    if (t.status().message().find("fuzz.json") == std::string::npos) std::abort();
    return 0;
  }
  if (!t->Validate().ok() || t->keys.size() < 2) std::abort();
  if (!(t->fps > 0 && t->fps <= 240)) std::abort();
  for (std::size_t k = 0; k < t->keys.size(); ++k) {
    if (t->keys[k].frame < 0 || !Finite(t->keys[k].point)) std::abort();
    if (k > 0 && t->keys[k].frame <= t->keys[k - 1].frame) std::abort();
  }
  const soi::Result<st::Trajectory> back = st::ParseTrajectory(st::TrajectoryToJson(*t), "again");
  if (!back.ok() || back->keys.size() != t->keys.size() || back->fps != t->fps) std::abort();
  for (std::size_t k = 0; k < t->keys.size(); ++k) {
    const st::TrajectoryKey &a = t->keys[k], &b = back->keys[k];
    if (a.frame != b.frame || a.point.u != b.point.u || a.point.v != b.point.v ||
        a.point.time_s != b.point.time_s || a.interpolation != b.interpolation)
      std::abort();
  }
  // Sampling (a bounded number of output frames, to keep each input fast).
  const int first = t->keys.front().frame, span = t->keys.back().frame - first;
  if (span > 20000) return 0;
  const std::vector<st::NavPoint> s = t->Sample();
  if (s.size() != static_cast<std::size_t>(span) + 1) std::abort();
  for (const st::NavPoint& p : s)
    if (!Finite(p)) std::abort();
  for (const st::TrajectoryKey& k : t->keys) {
    const st::NavPoint& p = s[static_cast<std::size_t>(k.frame - first)];
    if (p.u != k.point.u || p.v != k.point.v || p.time_s != k.point.time_s) std::abort();
  }
  return 0;
}
