#include "soi/common/camera/reprojection.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

namespace soi::camera {
namespace {

constexpr double kDeg = M_PI / 180.0;

Status CheckSize(const char* what, int width, int height) {
  if (width <= 0 || height <= 0) {
    return InvalidArgument(std::string(what) + ": size must be positive, got " +
                           std::to_string(width) + " x " + std::to_string(height));
  }
  return Status::Ok();
}

}  // namespace

Result<TargetView> TargetView::Cylindrical(int width, int height, double min_elevation_deg,
                                           double max_elevation_deg, double azimuth0_deg) {
  SOI_RETURN_IF_ERROR(CheckSize("cylindrical view", width, height));
  if (!(min_elevation_deg > -90 && max_elevation_deg < 90 &&
        min_elevation_deg < max_elevation_deg)) {
    return InvalidArgument(
        "cylindrical view: elevation range must satisfy -90 < min < max < 90 "
        "degrees, got [" +
        std::to_string(min_elevation_deg) + ", " + std::to_string(max_elevation_deg) + "]");
  }
  TargetView t;
  t.kind_ = Kind::kCylindrical;
  t.width_ = width;
  t.height_ = height;
  t.az0_ = azimuth0_deg * kDeg;
  const double top = std::tan(max_elevation_deg * kDeg),
               bottom = std::tan(min_elevation_deg * kDeg);
  t.a_ = top;
  t.b_ = (bottom - top) / height;
  return t;
}

Result<TargetView> TargetView::Equirectangular(int width, int height, double min_elevation_deg,
                                               double max_elevation_deg, double azimuth0_deg) {
  SOI_RETURN_IF_ERROR(CheckSize("equirectangular view", width, height));
  if (!(min_elevation_deg >= -90 && max_elevation_deg <= 90 &&
        min_elevation_deg < max_elevation_deg)) {
    return InvalidArgument(
        "equirectangular view: elevation range must satisfy -90 <= min < max <= 90 degrees, "
        "got [" +
        std::to_string(min_elevation_deg) + ", " + std::to_string(max_elevation_deg) + "]");
  }
  TargetView t;
  t.kind_ = Kind::kEquirectangular;
  t.width_ = width;
  t.height_ = height;
  t.az0_ = azimuth0_deg * kDeg;
  t.a_ = max_elevation_deg * kDeg;
  t.b_ = (min_elevation_deg - max_elevation_deg) * kDeg / height;
  return t;
}

Result<TargetView> TargetView::Perspective(int width, int height, double horizontal_fov_deg,
                                           const Eigen::Matrix3d& R_cam_view) {
  SOI_RETURN_IF_ERROR(CheckSize("perspective view", width, height));
  if (!(horizontal_fov_deg > 0 && horizontal_fov_deg < 180)) {
    return InvalidArgument("perspective view: horizontal_fov_deg must be in (0, 180), got " +
                           std::to_string(horizontal_fov_deg));
  }
  if (!((R_cam_view.transpose() * R_cam_view - Eigen::Matrix3d::Identity()).norm() < 1e-9 &&
        R_cam_view.determinant() > 0)) {
    return InvalidArgument("perspective view: R_cam_view must be a rotation matrix");
  }
  TargetView t;
  t.kind_ = Kind::kPerspective;
  t.width_ = width;
  t.height_ = height;
  t.focal_ = 0.5 * width / std::tan(0.5 * horizontal_fov_deg * kDeg);
  t.R_ = R_cam_view;
  return t;
}

Eigen::Matrix3d TargetView::LookAt(double azimuth_deg, double elevation_deg) {
  const double az = azimuth_deg * kDeg, el = elevation_deg * kDeg;
  const Eigen::Vector3d forward(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                std::sin(el));
  // Right = forward x up (up = +z), so that the view's y (down) is -up in the image plane.
  Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  if (right.norm() < 1e-12) right = Eigen::Vector3d(std::sin(az), -std::cos(az), 0);
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d R;
  R.col(0) = right;
  R.col(1) = down;
  R.col(2) = forward;
  return R;
}

Eigen::Vector3d TargetView::Direction(double u, double v) const {
  switch (kind_) {
    case Kind::kCylindrical: {
      const double az = az0_ - 2.0 * M_PI * (u + 0.5) / width_;
      return Eigen::Vector3d(std::cos(az), std::sin(az), a_ + b_ * (v + 0.5)).normalized();
    }
    case Kind::kEquirectangular: {
      const double az = az0_ - 2.0 * M_PI * (u + 0.5) / width_;
      const double el = a_ + b_ * (v + 0.5);
      return Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                             std::sin(el));
    }
    case Kind::kPerspective: {
      const Eigen::Vector3d d((u - 0.5 * (width_ - 1)) / focal_, (v - 0.5 * (height_ - 1)) / focal_,
                              1.0);
      return (R_ * d).normalized();
    }
  }
  return Eigen::Vector3d::Zero();
}

bool MapPixel(const CameraModel& source, const TargetView& view, const Eigen::Vector2d& out_px,
              Eigen::Vector2d* source_px) {
  // A point 1000 km out: exact for central models, and for the non-central one the direction
  // as seen from any point of the mirror (parallax below 1e-8 rad).
  const Eigen::Vector3d dir = view.Direction(out_px.x(), out_px.y());
  Eigen::Vector2d px;
  if (!source.Project(dir * 1e6, &px)) return false;
  if (!(px.x() >= 0 && px.y() >= 0 && px.x() <= source.width() - 1 &&
        px.y() <= source.height() - 1)) {
    return false;
  }
  *source_px = px;
  return true;
}

RemapTable BuildRemapTable(const CameraModel& source, const TargetView& view) {
  RemapTable t;
  t.map.create(view.height(), view.width(), CV_32FC2);
  t.valid.create(view.height(), view.width(), CV_8U);
  cv::parallel_for_(cv::Range(0, view.height()), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      auto* m = t.map.ptr<cv::Vec2f>(v);
      auto* ok = t.valid.ptr<uint8_t>(v);
      for (int u = 0; u < view.width(); ++u) {
        Eigen::Vector2d px;
        if (MapPixel(source, view, Eigen::Vector2d(u, v), &px)) {
          m[u] = cv::Vec2f(static_cast<float>(px.x()), static_cast<float>(px.y()));
          ok[u] = 255;
        } else {
          m[u] = cv::Vec2f(kInvalidRemap, kInvalidRemap);
          ok[u] = 0;
        }
      }
    }
  });
  return t;
}

cv::Mat ApplyRemap(const cv::Mat& image, const RemapTable& table, const cv::Scalar& fill) {
  cv::Mat out;
  cv::remap(image, out, table.map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, fill);
  return out;
}

}  // namespace soi::camera
