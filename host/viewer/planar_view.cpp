#include "planar_view.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "soi/host/render/views.hpp"

namespace soi::viewer::detail {

Status LoadViewScene(const std::filesystem::path& scene_file, ViewScene* out) {
  SOI_ASSIGN_OR_RETURN(out->scene, scene::LoadScene(scene_file));
  out->plan.emplace(out->scene);
  if (out->scene.proxy) {
    SOI_ASSIGN_OR_RETURN(render::ProxyGeometry proxy,
                         render::ProxyGeometry::Build(*out->scene.proxy));
    out->proxy.emplace(std::move(proxy));
  }
  return Status::Ok();
}

Result<PlanarView> MakePlanarView(const ViewerPose& pose, int width, int height,
                                  const camera::CameraModel& capture_camera, double eye_height) {
  if (width < 8 || height < 8 || width > 8192 || height > 8192) {
    return InvalidArgument("view size " + std::to_string(width) + "x" + std::to_string(height) +
                           ": each side must lie in [8, 8192]");
  }
  if (!std::isfinite(pose.x) || !std::isfinite(pose.y) || !std::isfinite(pose.yaw_deg) ||
      !(std::abs(pose.pitch_deg) < 90) || !(pose.fov_deg > 0 && pose.fov_deg < 180)) {
    return InvalidArgument(
        "view pose: position and heading must be finite, pitch in (-90, 90), fov in (0, 180)");
  }
  render::ViewSpec spec;
  spec.kind = render::ViewKind::kPlanar;
  spec.width = width;
  spec.height = height;
  spec.fov_deg = pose.fov_deg;
  spec.pitch_deg = pose.pitch_deg;
  PlanarView v;
  SOI_ASSIGN_OR_RETURN(v.camera, render::MakeViewCamera(spec, capture_camera));
  v.yaw_rad = pose.yaw_deg * std::numbers::pi / 180.0;
  v.view = render::View{v.camera.get(),
                        render::ViewPose(spec, geom::Vec3d(pose.x, pose.y, eye_height), v.yaw_rad)};
  return v;
}

}  // namespace soi::viewer::detail
