// Synthetic bearings for the tracking tests: the true ray from the camera to each fiducial,
// perturbed by isotropic angular noise.
#pragma once

#include <random>
#include <vector>

#include "soi/common/fiducial/fiducial_tracker.hpp"

namespace soi::fiducial::testing {

inline Bearing TrueBearing(const FiducialMap& map, int index, const geom::SE2d& cart,
                           const geom::SE3d& T_cart_camera) {
  const geom::SE3d T_world_camera = geom::LiftToSE3(cart, 0.0) * T_cart_camera;
  Bearing b;
  b.map_index = index;
  b.direction =
      (T_world_camera.inverse() * map[static_cast<std::size_t>(index)].centre()).normalized();
  return b;
}

inline Bearing NoisyBearing(const FiducialMap& map, int index, const geom::SE2d& cart,
                            const geom::SE3d& T_cart_camera, double sigma, std::mt19937_64& rng) {
  Bearing b = TrueBearing(map, index, cart, T_cart_camera);
  std::normal_distribution<double> n(0.0, sigma);
  const geom::Vec3d a =
      std::abs(b.direction.z()) < 0.9 ? geom::Vec3d::UnitZ() : geom::Vec3d::UnitX();
  const geom::Vec3d e1 = b.direction.cross(a).normalized();
  const geom::Vec3d e2 = b.direction.cross(e1);
  b.direction = (b.direction + n(rng) * e1 + n(rng) * e2).normalized();
  b.sigma_rad = sigma;
  return b;
}

inline std::vector<Bearing> NoisyBearings(const FiducialMap& map, const std::vector<int>& indices,
                                          const geom::SE2d& cart, const geom::SE3d& T_cart_camera,
                                          double sigma, std::mt19937_64& rng) {
  std::vector<Bearing> out;
  out.reserve(indices.size());
  for (int i : indices) out.push_back(NoisyBearing(map, i, cart, T_cart_camera, sigma, rng));
  return out;
}

inline geom::Vec3d PoseError(const geom::SE2d& est, const geom::SE2d& truth) {
  return {est.x - truth.x, est.y - truth.y, geom::SE2d::WrapAngle(est.theta - truth.theta)};
}

}  // namespace soi::fiducial::testing
