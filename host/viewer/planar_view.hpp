// What the viewer's two sources (a capture dataset, a sea) share: the scene they walk in (floor
// plan, proxy) and the planar view at a walk pose (the pose checked, the planar camera of its size
// and field of view built around the capture camera, the view at eye height). Plain functions.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/render/proxy_warp.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/viewer/walk_state.hpp"

namespace soi::viewer::detail {

// The scene a view source walks in; the proxy only when the scene has one (else the views are
// blended without warping).
struct ViewScene {
  scene::Scene scene;
  std::optional<scene::FloorPlan> plan;
  std::optional<render::ProxyGeometry> proxy;
};
Status LoadViewScene(const std::filesystem::path& scene_file, ViewScene* out);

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
