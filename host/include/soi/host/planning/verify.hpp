// What a check of a fiducial plan by a rendered capture takes and finds (host/eval's
// VerifyPlan does the check; the planning controller takes it as a PlanVerifier, so planning
// links no simulator). Plain data; thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::planning {

struct VerifyOptions {
  double viewpoint_spacing_m = 1.0;  // grid over the walkable floor
  double camera_height_m = 1.6;
  double target_bound_m = 0.03;
  double pixel_bound_px = 1.0;
  // The simulated fiducials are exactly where the plan put them; a mounting error bound can
  // still be asked for.
  double fiducial_bound_m = 0.0;
  int samples_per_pixel = 4;  // antialiasing of the rendered frames
  double decimation = 1.0;    // the detector's (1 = full quality)
  float min_decision_margin = 25.0f;
  int threads = 2;
  std::uint64_t seed = 1;   // the headings of the viewpoints
  Status Validate() const;  // Ok, or InvalidArgument naming the field
};

struct VerifiedViewpoint {
  geom::Vec2d position = geom::Vec2d::Zero();  // true
  double heading = 0;
  int detected = 0;        // fiducials detected and in the plan
  bool estimated = false;  // the cart's estimator gave a pose
  double bound_m = std::numeric_limits<double>::infinity();
  double true_error_m = std::numeric_limits<double>::quiet_NaN();
  bool meets = false;   // bounded and within the target
  bool within = false;  // the true error is within the bound
};

struct VerifyResult {
  std::vector<VerifiedViewpoint> viewpoints;
  int estimated = 0;
  int bounded = 0;
  double fraction_meets = 0;   // of all viewpoints (no pose or no bound: not met)
  double fraction_within = 0;  // of the bounded viewpoints
  double bound_over_true_error_median = 0;
  double seconds = 0;
};

using VerifyProgressFn = std::function<void(std::size_t done, std::size_t total)>;

// The check itself: `planned` is the scene with the plan's fiducials.
using PlanVerifier = std::function<Result<VerifyResult>(
    const scene::Scene& planned, const camera::CameraModel& camera, const VerifyOptions& options,
    const VerifyProgressFn& progress)>;

}  // namespace soi::planning
