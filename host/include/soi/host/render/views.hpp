// The output views of the renderer: omnidirectional in the capture camera's own model (at any
// size), cylindrical panoramas and planar pinhole views of any field of view and direction.
// Each is a camera::CameraModel, so the warp treats them alike.
#pragma once

#include <memory>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::render {

// A cylindrical panorama as a camera (camera frame of camera_model.hpp, z up): column c looks at
// azimuth 2 pi (c + 0.5) / width from +x toward +y, row r at elevation
// el_max - (r + 0.5) (el_max - el_min) / height, as camera::CylindricalPanorama lays it out.
// Immutable; thread-safe.
class CylindricalCamera final : public camera::CameraModel {
 public:
  // InvalidArgument on sizes below 1 or elevations outside -89..89 with min < max.
  static Result<std::unique_ptr<CylindricalCamera>> Create(int width, int height,
                                                           double elevation_min_deg,
                                                           double elevation_max_deg);
  const char* ModelName() const override { return "cylindrical"; }
  bool IsCentral() const override { return true; }
  std::span<const char* const> ParameterNames() const override;
  std::span<const double> Parameters() const override { return params_; }
  bool Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* pixel) const override;
  bool Unproject(const Eigen::Vector2d& pixel, camera::Ray* ray) const override;
  bool ProjectJacobian(const Eigen::Vector3d& p_cam, Eigen::Vector2d* pixel,
                       camera::RowJacobian23* j_point, double* j_params) const override;
  std::unique_ptr<camera::CameraModel> Clone() const override;

 private:
  CylindricalCamera(int w, int h, double el_min, double el_max);
  std::array<double, 2> params_;  // elevation min, max (degrees)
};

enum class ViewKind { kOmni, kCylindrical, kPlanar };
const char* ViewKindName(ViewKind kind);

struct ViewSpec {
  ViewKind kind = ViewKind::kOmni;
  int width = 512, height = 512;
  double fov_deg = 60;                                     // planar: horizontal field of view
  double elevation_min_deg = -30, elevation_max_deg = 30;  // cylindrical
  double pitch_deg = 0;                                    // planar: above the horizon
};

// The camera of an output view. kOmni scales the capture camera to width x height (the
// parameters named fx, fy, cx, cy, focal_radius); InvalidArgument naming the field otherwise.
Result<std::unique_ptr<camera::CameraModel>> MakeViewCamera(const ViewSpec& spec,
                                                            const camera::CameraModel& capture);

// The pose of an output view at `position` facing heading `yaw` (radians from +x toward +y):
// omnidirectional and cylindrical views have z up (as the capture camera), planar views look
// along the heading, tilted up by the spec's pitch.
geom::SE3d ViewPose(const ViewSpec& spec, const geom::Vec3d& position, double yaw);

}  // namespace soi::render
