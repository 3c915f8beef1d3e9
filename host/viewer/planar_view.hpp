// The viewer's planar view at a walk pose, shared by the view sources (a capture dataset, a
// sea): the pose checked, the planar camera of its size and field of view built around the
// capture camera, and the view at eye height. Plain functions, no state.
#pragma once

#include <memory>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/viewer/walk_state.hpp"

namespace soi::viewer::detail {

struct PlanarView {
  std::unique_ptr<camera::CameraModel> camera;
  render::View view;  // points at `camera`
  double yaw_rad = 0;
};

// kInvalidArgument for a size outside [8, 8192] or a pose that is not finite (pitch in (-90,
// 90), field of view in (0, 180)).
Result<PlanarView> MakePlanarView(const ViewerPose& pose, int width, int height,
                                  const camera::CameraModel& capture_camera, double eye_height);

}  // namespace soi::viewer::detail
