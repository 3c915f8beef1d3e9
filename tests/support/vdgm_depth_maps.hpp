// Depth maps with known shapes for the VDGM tests and benchmark: a sphere in front of nothing (a
// close-up object), a step (a self-occlusion), each with an optional chipped boundary (the rough
// mesh's missing volume).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "soi/host/vdgm/depth_modification.hpp"

namespace soi::vdgm::testing {

inline DepthMap Empty(int w, int h) {
  DepthMap d;
  d.width = w;
  d.height = h;
  d.depth.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0.0f);
  return d;
}

inline float& At(DepthMap& d, int x, int y) {
  return d.depth[static_cast<std::size_t>(y) * static_cast<std::size_t>(d.width) +
                 static_cast<std::size_t>(x)];
}
inline float At(const DepthMap& d, int x, int y) {
  return d.depth[static_cast<std::size_t>(y) * static_cast<std::size_t>(d.width) +
                 static_cast<std::size_t>(x)];
}

// A sphere of `radius_px` on the image at (cx, cy), its nearest point at depth z0 and its
// silhouette at z0 + r (metres; r = radius_px * metres_per_px). `chip` > 0 takes random bites
// of up to that many pixels out of the silhouette (missing volume); noise in metres.
inline DepthMap Sphere(int w, int h, double cx, double cy, double radius_px, double z0 = 1.0,
                       double metres_per_px = 0.001, double chip = 0, double noise = 0,
                       std::uint64_t seed = 1) {
  DepthMap d = Empty(w, h);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  // Bites: a few centres on the rim with radii up to `chip`.
  std::vector<std::array<double, 3>> bites;
  for (int i = 0; chip > 0 && i < 12; ++i) {
    const double a = 2 * M_PI * u(rng);
    bites.push_back({cx + radius_px * std::cos(a), cy + radius_px * std::sin(a), chip * u(rng)});
  }
  const double r_m = radius_px * metres_per_px;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double dx = (x - cx) * metres_per_px, dy = (y - cy) * metres_per_px;
      const double q = r_m * r_m - dx * dx - dy * dy;
      if (q < 0) continue;
      bool bitten = false;
      for (const auto& b : bites) bitten |= std::hypot(x - b[0], y - b[1]) < b[2];
      if (bitten) continue;
      At(d, x, y) = static_cast<float>(z0 + r_m - std::sqrt(q) + noise * n01(rng));
    }
  }
  return d;
}

}  // namespace soi::vdgm::testing
