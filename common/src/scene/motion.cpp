// Object motion: keyframes, period, spin and parent chains evaluated at a scene time
// (motion.hpp; the file syntax is docs/scene-format.md).
#include "soi/common/scene/motion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <unordered_map>

#include "parents.hpp"

namespace soi::scene {
namespace {

// num / den in [0, 1]; 0 for NaN (keys out of order in a scene not yet validated).
double Fraction(double num, double den) {
  const double u = num / den;
  return u > 0 ? std::min(u, 1.0) : 0.0;
}

// The keys' pose at time t (T_parent_object, before spin); `keys` is not empty.
geom::SE3d KeyedPose(const Motion& m, double t) {
  const std::vector<PoseKey>& k = m.keys;
  if (k.size() == 1) return k.front().pose;
  const double t0 = k.front().t, t1 = k.back().t;
  double tau = t;
  if (m.period > 0) {
    // fmod is exact, so the phase of a huge t is as good as that of a small one.
    double phase = std::fmod(t - t0, m.period);
    if (phase < 0) phase += m.period;
    if (phase >= m.period) phase = 0;  // a tiny negative phase rounded up to the period
    const double span = t1 - t0;
    if (phase >= span) {
      // After the last key the loop runs back to the first, so it has no seam.
      const double gap = m.period - span;
      if (!(gap > 0)) return k.back().pose;
      return geom::Interpolate(k.back().pose, k.front().pose, Fraction(phase - span, gap));
    }
    tau = t0 + phase;
  }
  if (!(tau > t0)) return k.front().pose;  // before the keys (and a NaN time)
  if (tau >= t1) return k.back().pose;
  const auto after = std::upper_bound(k.begin(), k.end(), tau,
                                      [](double v, const PoseKey& key) { return v < key.t; });
  if (after == k.end()) return k.back().pose;  // key times out of order: an invalid scene
  const PoseKey& b = *after;
  const PoseKey& a = *(after - 1);
  return geom::Interpolate(a.pose, b.pose, Fraction(tau - a.t, b.t - a.t));
}

int IndexOf(const Scene& scene, const std::string& name) {
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    if (scene.objects[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

namespace detail {

ParentTree ParentsOf(const Scene& scene) {
  const std::size_t n = scene.objects.size();
  ParentTree tree;
  tree.named.assign(n, -1);
  std::unordered_map<std::string_view, int> index;
  for (std::size_t i = 0; i < n; ++i) index.emplace(scene.objects[i].name, static_cast<int>(i));
  for (std::size_t i = 0; i < n; ++i) {
    const std::string& parent = scene.objects[i].motion.parent;
    if (parent.empty()) continue;
    if (const auto it = index.find(parent); it != index.end()) tree.named[i] = it->second;
  }
  tree.parent = tree.named;
  tree.order.reserve(n);
  // Walk up from each object not yet placed until a placed one or the world; a walk that meets
  // itself is a cycle, cut at the link that closed it.
  enum : char { kNew, kOpen, kPlaced };
  std::vector<char> state(n, kNew);
  std::vector<std::size_t> path;
  for (std::size_t i = 0; i < n; ++i) {
    path.clear();
    int at = static_cast<int>(i);
    while (at >= 0 && state[static_cast<std::size_t>(at)] == kNew) {
      state[static_cast<std::size_t>(at)] = kOpen;
      path.push_back(static_cast<std::size_t>(at));
      at = tree.named[static_cast<std::size_t>(at)];
    }
    if (at >= 0 && state[static_cast<std::size_t>(at)] == kOpen) tree.parent[path.back()] = -1;
    for (auto it = path.rbegin(); it != path.rend(); ++it) {
      state[*it] = kPlaced;
      tree.order.push_back(*it);
    }
  }
  return tree;
}

}  // namespace detail

geom::SE3d LocalPoseAt(const Object& object, double t) {
  const Motion& m = object.motion;
  geom::SE3d pose = m.keys.empty() ? object.pose : KeyedPose(m, t);
  const double angle = m.spin_rate * t;
  // Skipped at zero so a still object's pose comes back bit for bit.
  if (angle != 0 && std::isfinite(angle)) {
    pose = pose * geom::SE3d(geom::SE3d::Quat(Eigen::AngleAxisd(angle, m.spin_axis.normalized())),
                             Vec3d::Zero());
  }
  return pose;
}

geom::SE3d ObjectPoseAt(const Scene& scene, std::size_t index, double t) {
  if (index >= scene.objects.size()) return geom::SE3d::Identity();
  // The chain up to the world, each object at most once (a cycle stops there).
  std::vector<std::size_t> chain{index};
  std::vector<char> seen(scene.objects.size(), 0);
  seen[index] = 1;
  while (!scene.objects[chain.back()].motion.parent.empty()) {
    const int p = IndexOf(scene, scene.objects[chain.back()].motion.parent);
    if (p < 0 || seen[static_cast<std::size_t>(p)]) break;
    seen[static_cast<std::size_t>(p)] = 1;
    chain.push_back(static_cast<std::size_t>(p));
  }
  // Composed from the world down, as ObjectPosesAt does, so both agree exactly.
  geom::SE3d pose = LocalPoseAt(scene.objects[chain.back()], t);
  for (auto it = chain.rbegin() + 1; it != chain.rend(); ++it) {
    pose = pose * LocalPoseAt(scene.objects[*it], t);
  }
  return pose;
}

std::vector<geom::SE3d> ObjectPosesAt(const Scene& scene, double t) {
  const detail::ParentTree tree = detail::ParentsOf(scene);
  std::vector<geom::SE3d> poses(scene.objects.size());
  for (const std::size_t i : tree.order) {
    const geom::SE3d local = LocalPoseAt(scene.objects[i], t);
    const int p = tree.parent[i];
    poses[i] = p < 0 ? local : poses[static_cast<std::size_t>(p)] * local;
  }
  return poses;
}

Scene SceneAt(const Scene& scene, double t) {
  Scene out = scene;
  const std::vector<geom::SE3d> poses = ObjectPosesAt(scene, t);
  for (std::size_t i = 0; i < out.objects.size(); ++i) {
    Object& o = out.objects[i];
    // Object::pose is about to hold the world pose; one key keeps the local one.
    if (o.motion.declared() && o.motion.keys.empty()) o.motion.keys.push_back({0.0, o.pose});
    o.pose = poses[i];
  }
  return out;
}

bool SceneMoves(const Scene& scene) {
  // An object riding on a moving one needs that one to move: its own motion is enough.
  return std::any_of(scene.objects.begin(), scene.objects.end(),
                     [](const Object& o) { return o.motion.moves(); });
}

double MotionEnd(const Scene& scene) {
  double end = 0;  // scene time starts at 0: keys all before it change nothing after it
  for (const Object& o : scene.objects) {
    const Motion& m = o.motion;
    if (!m.moves()) continue;
    if (m.spin_rate != 0 || m.period > 0) return std::numeric_limits<double>::infinity();
    end = std::max(end, m.keys.back().t);
  }
  return end;
}

}  // namespace soi::scene
