// Verification of a fiducial plan by a simulated capture (docs/fiducial-planning.md): frames
// ray-traced by the simulator's renderer at viewpoints over the walkable floor of the planned
// scene, the fiducials detected on the whole frame by the cart's tracker (as host/track does),
// the pose estimated from the detections by the cart's estimator, and each frame's error bound
// (host/errormodel) from the detections and the planned fiducial positions checked against the
// true error (the estimate against the viewpoint it was rendered from).
//
// Not thread-safe; each call renders with the threads it is given.
#pragma once

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/planning/verify.hpp"

namespace soi::planning {

// `planned` is the scene with the plan's fiducials (what `soi plan-fiducials` writes).
Result<VerifyResult> VerifyPlan(const scene::Scene& planned, const camera::CameraModel& camera,
                                const VerifyOptions& options,
                                const VerifyProgressFn& progress = {});

}  // namespace soi::planning
