#include "soi/common/camera/panorama.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace soi::camera {

namespace {

constexpr int kMaxSide = kMaxRemapSide;
constexpr double kDeg = M_PI / 180.0;

Eigen::Vector3d Direction(double azimuth_rad, double elevation_rad) {
  const double ce = std::cos(elevation_rad);
  return {ce * std::cos(azimuth_rad), ce * std::sin(azimuth_rad), std::sin(elevation_rad)};
}

}  // namespace

Status PanoramaOptions::Validate() const {
  if (width < 1 || width > kMaxSide) {
    return InvalidArgument("panorama width " + std::to_string(width) + ": expected 1.." +
                           std::to_string(kMaxSide));
  }
  if (height < 1 || height > kMaxSide) {
    return InvalidArgument("panorama height " + std::to_string(height) + ": expected 1.." +
                           std::to_string(kMaxSide));
  }
  if (elevation_min_deg.has_value() != elevation_max_deg.has_value()) {
    return InvalidArgument(
        "panorama elevation_min_deg and elevation_max_deg: expected both or neither");
  }
  if (elevation_min_deg) {
    const double lo = *elevation_min_deg, hi = *elevation_max_deg;
    if (!std::isfinite(lo) || lo < -90.0 || lo > 90.0) {
      return InvalidArgument("panorama elevation_min_deg " + std::to_string(lo) +
                             ": expected a finite value in [-90, 90]");
    }
    if (!std::isfinite(hi) || hi < -90.0 || hi > 90.0) {
      return InvalidArgument("panorama elevation_max_deg " + std::to_string(hi) +
                             ": expected a finite value in [-90, 90]");
    }
    if (!(lo < hi)) {
      return InvalidArgument("panorama elevation_min_deg " + std::to_string(lo) +
                             ": expected below elevation_max_deg " + std::to_string(hi));
    }
  }
  return Status::Ok();
}

std::optional<ElevationRange> ElevationRangeOf(const CameraModel& camera, double step_deg) {
  if (!(step_deg > 0.0)) step_deg = 0.25;
  constexpr int kAzimuths = 64;
  std::optional<ElevationRange> range;
  const int steps = static_cast<int>(std::ceil(180.0 / step_deg));
  for (int i = 0; i <= steps; ++i) {
    const double el = std::min(-90.0 + i * step_deg, 90.0);
    bool seen = false;
    for (int a = 0; a < kAzimuths && !seen; ++a)
      seen = ImageOfRay(camera, Direction(2.0 * M_PI * a / kAzimuths, el * kDeg)).has_value();
    if (!seen) continue;
    if (!range) range = ElevationRange{el, el};
    range->min_deg = std::min(range->min_deg, el);
    range->max_deg = std::max(range->max_deg, el);
  }
  return range;
}

Result<CylindricalPanorama> CylindricalPanorama::Create(const CameraSpec& spec,
                                                        const PanoramaOptions& options) {
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<CameraModel> camera, CreateCameraModel(spec));
  return Create(*camera, options);
}

Result<CylindricalPanorama> CylindricalPanorama::Create(const CameraModel& camera,
                                                        const PanoramaOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (camera.width() < 1 || camera.height() < 1) {
    return InvalidArgument("panorama: camera image " + std::to_string(camera.width()) + "x" +
                           std::to_string(camera.height()) + ": expected a positive size");
  }
  CylindricalPanorama p;
  p.width_ = options.width;
  p.height_ = options.height;
  if (options.elevation_min_deg) {
    p.el_min_deg_ = *options.elevation_min_deg;
    p.el_max_deg_ = *options.elevation_max_deg;
  } else {
    p.el_min_deg_ = kDefaultElevationMinDeg;
    p.el_max_deg_ = kDefaultElevationMaxDeg;
    if (const std::optional<ElevationRange> seen = ElevationRangeOf(camera)) {
      const double lo = std::max(seen->min_deg, kDefaultElevationMinDeg);
      const double hi = std::min(seen->max_deg, kDefaultElevationMaxDeg);
      if (lo < hi) {
        p.el_min_deg_ = lo;
        p.el_max_deg_ = hi;
      }
    }
  }
  SOI_ASSIGN_OR_RETURN(RayRemap remap,
                       RayRemap::Create(camera, p.width_, p.height_,
                                        [&p](int c, int r) -> std::optional<Eigen::Vector3d> {
                                          return p.RayAt(c, r);
                                        }));
  p.remap_ = std::move(remap);
  return p;
}

Eigen::Vector3d CylindricalPanorama::RayAt(int c, int r) const {
  const double az = 2.0 * M_PI * static_cast<double>(c) / width_;
  const double el = el_max_deg_ - (r + 0.5) * (el_max_deg_ - el_min_deg_) / height_;
  return Direction(az, el * kDeg);
}

}  // namespace soi::camera
