#include "soi/host/render/views.hpp"

#include <array>
#include <cmath>
#include <string>

namespace soi::render {

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr std::array<const char*, 2> kCylNames = {"elevation_min_deg", "elevation_max_deg"};
}  // namespace

CylindricalCamera::CylindricalCamera(int w, int h, double el_min, double el_max)
    : CameraModel(w, h), params_{el_min, el_max} {}

Result<std::unique_ptr<CylindricalCamera>> CylindricalCamera::Create(int width, int height,
                                                                     double el_min, double el_max) {
  if (width < 1 || height < 1 || width > 16384 || height > 16384) {
    return InvalidArgument("cylindrical view: size " + std::to_string(width) + "x" +
                           std::to_string(height) + " (expected 1..16384 each)");
  }
  if (!(el_min >= -89 && el_max <= 89 && el_min < el_max)) {
    return InvalidArgument(
        "cylindrical view: elevations must lie in -89..89 degrees with min < max");
  }
  return std::unique_ptr<CylindricalCamera>(new CylindricalCamera(width, height, el_min, el_max));
}

std::span<const char* const> CylindricalCamera::ParameterNames() const {
  return kCylNames;
}

bool CylindricalCamera::Project(const Eigen::Vector3d& p, Eigen::Vector2d* pixel) const {
  const double rho = std::hypot(p.x(), p.y());
  if (!(rho > 1e-12)) return false;
  double phi = std::atan2(p.y(), p.x());
  if (phi < 0) phi += 2 * M_PI;
  const double el = std::atan2(p.z(), rho) / kDeg;
  if (el < params_[0] || el > params_[1]) return false;
  const double w = width(), h = height();
  *pixel = {phi / (2 * M_PI) * w - 0.5, (params_[1] - el) / (params_[1] - params_[0]) * h - 0.5};
  return true;
}

bool CylindricalCamera::Unproject(const Eigen::Vector2d& px, camera::Ray* ray) const {
  if (!InImage(px)) return false;
  const double phi = 2 * M_PI * (px.x() + 0.5) / width();
  const double el = (params_[1] - (px.y() + 0.5) * (params_[1] - params_[0]) / height()) * kDeg;
  ray->origin.setZero();
  ray->direction = {std::cos(el) * std::cos(phi), std::cos(el) * std::sin(phi), std::sin(el)};
  return true;
}

bool CylindricalCamera::ProjectJacobian(const Eigen::Vector3d& p, Eigen::Vector2d* pixel,
                                        camera::RowJacobian23* j_point, double* j_params) const {
  if (!Project(p, pixel)) return false;
  // Central differences: the renderer never optimises through this model.
  if (j_point != nullptr) {
    const double h = 1e-6 * std::max(1.0, p.norm());
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d a = p, b = p;
      a[k] += h;
      b[k] -= h;
      Eigen::Vector2d pa, pb;
      if (!Project(a, &pa) || !Project(b, &pb)) return false;
      j_point->col(k) = (pa - pb) / (2 * h);
    }
  }
  if (j_params != nullptr) std::fill_n(j_params, 4, 0.0);
  return true;
}

std::unique_ptr<camera::CameraModel> CylindricalCamera::Clone() const {
  return std::unique_ptr<camera::CameraModel>(
      new CylindricalCamera(width(), height(), params_[0], params_[1]));
}

const char* ViewKindName(ViewKind kind) {
  switch (kind) {
    case ViewKind::kOmni: return "omni";
    case ViewKind::kCylindrical: return "cylindrical";
    case ViewKind::kPlanar: return "planar";
  }
  return "?";
}

Result<std::unique_ptr<camera::CameraModel>> MakeViewCamera(const ViewSpec& spec,
                                                            const camera::CameraModel& capture) {
  if (spec.width < 1 || spec.height < 1 || spec.width > 16384 || spec.height > 16384) {
    return InvalidArgument("view: size " + std::to_string(spec.width) + "x" +
                           std::to_string(spec.height) + " (expected 1..16384 each)");
  }
  switch (spec.kind) {
    case ViewKind::kOmni: {
      camera::CameraSpec s = capture.Spec();
      if (s.width == spec.width && s.height == spec.height) return capture.Clone();
      const double sx = static_cast<double>(spec.width) / s.width;
      const double sy = static_cast<double>(spec.height) / s.height;
      for (auto& [name, value] : s.parameters) {
        if (name == "fx" || name == "focal_radius") {
          value *= sx;
        } else if (name == "fy") {
          value *= sy;
        } else if (name == "cx") {
          value = (value + 0.5) * sx - 0.5;
        } else if (name == "cy") {
          value = (value + 0.5) * sy - 0.5;
        }
      }
      if (s.parameters.count("focal_radius") != 0 && std::abs(sx - sy) > 1e-12) {
        return InvalidArgument("view: omni size " + std::to_string(spec.width) + "x" +
                               std::to_string(spec.height) +
                               " changes the aspect of a model with one focal_radius");
      }
      s.width = spec.width;
      s.height = spec.height;
      return camera::CreateCameraModel(s);
    }
    case ViewKind::kCylindrical: {
      auto c = CylindricalCamera::Create(spec.width, spec.height, spec.elevation_min_deg,
                                         spec.elevation_max_deg);
      if (!c.ok()) return c.status();
      return std::unique_ptr<camera::CameraModel>(std::move(c.value()));
    }
    case ViewKind::kPlanar: {
      if (!(spec.fov_deg > 0 && spec.fov_deg < 179)) {
        return InvalidArgument("view: fov " + std::to_string(spec.fov_deg) +
                               " degrees (expected 0 < fov < 179)");
      }
      const double f = 0.5 * spec.width / std::tan(0.5 * spec.fov_deg * kDeg);
      return camera::CreateCameraModel({"pinhole_radtan",
                                        1,
                                        spec.width,
                                        spec.height,
                                        {{"fx", f},
                                         {"fy", f},
                                         {"cx", (spec.width - 1) / 2.0},
                                         {"cy", (spec.height - 1) / 2.0}}});
    }
  }
  return InvalidArgument("view: unknown kind");
}

geom::SE3d ViewPose(const ViewSpec& spec, const geom::Vec3d& position, double yaw) {
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  if (spec.kind != ViewKind::kPlanar) return geom::SE3d(Rz, position);
  // Pinhole frame: x right, y down, z forward; forward is +x of the heading frame, tilted up.
  const double p = spec.pitch_deg * kDeg;
  const Eigen::Vector3d fwd(std::cos(p), 0, std::sin(p));
  const Eigen::Vector3d right(0, -1, 0);
  const Eigen::Vector3d down = fwd.cross(right);  // y = z cross x, a right-handed frame
  Eigen::Matrix3d R;
  R.col(0) = right;
  R.col(1) = down;
  R.col(2) = fwd;
  return geom::SE3d(Rz * R, position);
}

}  // namespace soi::render
