// The per-image pose error bound (docs/error-model.md): the region of the floor that may contain
// an image's centre of projection, given a bound on every detection's error and on every mapped
// fiducial's distance from its true position, and that region's worst-case distance from the
// pose estimate.
//
// The cart moves on a plane at a known camera height with known roll and pitch; its position and
// heading are unknown. A candidate position p is in the region when some heading psi turns the
// direction from p to every mapped fiducial i to within beta_i(p) of the measured ray:
//   beta_i(p) = epsilon_i + asin(delta / D_i(p)),
// the detection's angular bound plus the angle a fiducial displacement of delta subtends at
// distance D_i. Each fiducial admits an arc of headings (a spherical cap about the measured ray);
// p is feasible when the arcs meet. Whenever the noise stays within its bounds the truth meets
// this, so the region contains it and the bound is conservative. The region is found by marching
// outward from the estimate along evenly spaced directions (the farthest feasible point of each,
// widened by the angular gap between directions).
//
// Pure functions: thread-safe.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <span>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"

namespace soi::errormodel {

using Vec2d = Eigen::Vector2d;
using Vec3d = Eigen::Vector3d;

// One fiducial seen in an image.
struct BearingObs {
  Vec3d fiducial = Vec3d::Zero();   // its mapped position, world frame
  Vec3d direction = Vec3d::Zero();  // the observed ray in the world frame at the estimated
                                    // orientation (its heading may be wrong: only azimuth
                                    // differences and elevations are used)
  double epsilon_rad = 0;           // bound on the angle between observed and true ray
};

struct ErrorModelOptions {
  double fiducial_bound_m = 0.01;  // every mapped fiducial lies within this of the truth
  int directions = 72;             // marching directions
  double resolution_m = 0.0005;    // marching step
  double max_radius_m = 2.0;       // a region reaching this far is unbounded
  // When > 0, stop as soon as the region is known to reach beyond this (the planner only asks
  // whether a bound is met): bounded is then false and exceeded true.
  double give_up_beyond_m = 0;
  Status Validate() const;  // Ok, or InvalidArgument naming the field
};

struct RegionBound {
  bool bounded = false;  // false: fewer than two usable fiducials, or the region reaches
                         // max_radius_m (bound_m is then infinite)
  double bound_m = std::numeric_limits<double>::infinity();
  int fiducials = 0;  // usable observations (finite, fiducial not at the camera)
  bool estimate_in_region = false;
  bool exceeded = false;       // stopped early: the region reaches beyond give_up_beyond_m
  std::vector<Vec2d> outline;  // the farthest feasible point per direction (world x, y)
};

// The region and its bound around `estimate` (world x, y) at `camera_z`.
RegionBound BoundRegion(const Vec2d& estimate, double camera_z, std::span<const BearingObs> obs,
                        const ErrorModelOptions& options = {});

// Whether position p meets every constraint (see the file comment).
bool InRegion(const Vec2d& p, double camera_z, std::span<const BearingObs> obs,
              double fiducial_bound_m);

// The angular bound of a detection at `pixel` whose error is at most `pixel_bound_px`: the
// largest angle between the pixel's ray and the rays of 16 pixels on the circle of that radius
// around it (the camera's angular resolution varies over the image). NaN when the pixel has no
// ray.
double AngularBound(const camera::CameraModel& camera, const Vec2d& pixel, double pixel_bound_px);

}  // namespace soi::errormodel
