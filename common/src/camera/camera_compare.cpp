#include "soi/common/camera/camera_compare.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace soi::camera {

Result<CameraDifference> CompareCameras(const CameraSpec& assumed, const CameraSpec& actual,
                                        double range_m) {
  if (!(range_m > 0) || !std::isfinite(range_m))
    return InvalidArgument("range_m: expected a positive distance (metres)");
  SOI_ASSIGN_OR_RETURN(auto a, CreateCameraModel(assumed));
  SOI_ASSIGN_OR_RETURN(auto b, CreateCameraModel(actual));
  if (a->width() != b->width() || a->height() != b->height()) {
    return InvalidArgument("cameras of different sizes (" + std::to_string(a->width()) + "x" +
                           std::to_string(a->height()) + " and " + std::to_string(b->width()) +
                           "x" + std::to_string(b->height()) + ") cannot be compared");
  }
  CameraDifference d;
  double sum2 = 0;
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (int it = 1; it <= 45; ++it) {
    const double theta = it * 2.0 * kDeg;
    for (int ip = 0; ip < 72; ++ip) {
      const double phi = ip * 5.0 * kDeg;
      const Eigen::Vector3d p(range_m * std::sin(theta) * std::cos(phi),
                              range_m * std::sin(theta) * std::sin(phi),
                              -range_m * std::cos(theta));
      Eigen::Vector2d pa, pb;
      if (!a->Project(p, &pa) || !b->Project(p, &pb) || !a->InImage(pa) || !b->InImage(pb))
        continue;
      const double e = (pa - pb).norm();
      sum2 += e * e;
      d.max_px = std::max(d.max_px, e);
      ++d.directions;
    }
  }
  if (d.directions == 0) return InvalidArgument("the cameras share no imaged direction");
  d.rms_px = std::sqrt(sum2 / d.directions);
  return d;
}

}  // namespace soi::camera
