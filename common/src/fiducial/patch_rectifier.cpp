#include "soi/common/fiducial/patch_rectifier.hpp"

#include <algorithm>
#include <cmath>

namespace soi::fiducial {

bool PatchRectifier::Aim(const geom::Vec3d& direction, const geom::Vec3d& up, double fov_rad,
                         int size, PatchGeometry* patch) {
  if (!direction.allFinite() || !up.allFinite() || size <= 0 || !(fov_rad > 0) || fov_rad >= 3.0) {
    return false;
  }
  const geom::Vec3d z = direction.normalized();
  geom::Vec3d down = -(up - up.dot(z) * z);  // patch v points down the image
  if (down.norm() < 1e-6) return false;
  down.normalize();
  const geom::Vec3d x = down.cross(z);  // right-handed: x = y cross z
  const double f = 0.5 * size / std::tan(0.5 * fov_rad);
  const double c = 0.5 * (size - 1);
  patch->ray_from_px.col(0) = x / f;
  patch->ray_from_px.col(1) = down / f;
  patch->ray_from_px.col(2) = z - (c / f) * (x + down);
  patch->width = patch->height = size;
  patch->centre_px = {c, c};
  return true;
}

bool PatchRectifier::AimAtPlane(const geom::Vec3d& centre, const geom::Vec3d& right,
                                const geom::Vec3d& down, double metres_per_px, int width,
                                int height, PatchGeometry* patch) {
  if (!centre.allFinite() || !right.allFinite() || !down.allFinite() || width <= 0 || height <= 0 ||
      !(metres_per_px > 0) || !std::isfinite(metres_per_px)) {
    return false;
  }
  const geom::Vec3d n = right.cross(down);
  if (n.norm() < 1e-6) return false;
  const double cu = 0.5 * (width - 1), cv = 0.5 * (height - 1);
  Eigen::Matrix3d M;
  M.col(0) = metres_per_px * right;
  M.col(1) = metres_per_px * down;
  M.col(2) = centre - cu * M.col(0) - cv * M.col(1);
  // A plane through the centre of projection would be seen edge-on.
  if (!(std::abs(centre.dot(n)) > 1e-9 * centre.norm()) || centre.norm() == 0) return false;
  patch->ray_from_px = M;
  patch->width = width;
  patch->height = height;
  patch->centre_px = {cu, cv};
  return true;
}

geom::Vec3d PatchRectifier::PatchRay(const PatchGeometry& patch, const geom::Vec2d& patch_px) {
  return (patch.ray_from_px * geom::Vec3d(patch_px.x(), patch_px.y(), 1.0)).normalized();
}

bool PatchRectifier::PatchToImage(const PatchGeometry& patch, const geom::Vec2d& patch_px,
                                  geom::Vec2d* image_px) const {
  return camera_->Project(PatchRay(patch, patch_px), image_px);
}

Status PatchRectifier::Rectify(const image::ConstImageView& frame, const PatchGeometry& patch,
                               std::uint8_t* out) const {
  if (frame.format != image::PixelFormat::kGray8 && frame.format != image::PixelFormat::kRgb8) {
    return InvalidArgument(std::string("patch rectifier: frame format ") +
                           image::PixelFormatName(frame.format) + ", expected gray8 or rgb8");
  }
  if (patch.width <= 0 || patch.height <= 0 || frame.empty()) {
    return InvalidArgument("patch rectifier: empty patch or frame");
  }
  const int channels = frame.format == image::PixelFormat::kRgb8 ? 3 : 1;
  const int w = patch.width;
  const double max_x = frame.width - 1, max_y = frame.height - 1;
  const geom::Vec3d step = patch.ray_from_px.col(0);
  for (int v = 0; v < patch.height; ++v) {
    // Row start and step of the (unnormalised) ray; Project only needs the direction.
    const geom::Vec3d row0 = patch.ray_from_px * geom::Vec3d(0.0, v, 1.0);
    std::uint8_t* dst = out + static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    for (int u = 0; u < w; ++u) {
      geom::Vec2d px;
      const geom::Vec3d ray = row0 + step * u;
      if (!camera_->Project(ray, &px) ||
          !(px.x() >= 0 && px.y() >= 0 && px.x() <= max_x && px.y() <= max_y)) {
        dst[u] = 0;
        continue;
      }
      const int x0 = std::min(static_cast<int>(px.x()), frame.width - 2);
      const int y0 = std::min(static_cast<int>(px.y()), frame.height - 2);
      const double ax = px.x() - x0, ay = px.y() - y0;
      const std::uint8_t* r0 = frame.row(y0) + static_cast<std::ptrdiff_t>(x0) * channels;
      const std::uint8_t* r1 = frame.row(y0 + 1) + static_cast<std::ptrdiff_t>(x0) * channels;
      double a = 0, b = 0, cc = 0, d = 0;
      if (channels == 1) {
        a = r0[0], b = r0[1], cc = r1[0], d = r1[1];
      } else {
        a = r0[0] + r0[1] + r0[2];
        b = r0[3] + r0[4] + r0[5];
        cc = r1[0] + r1[1] + r1[2];
        d = r1[3] + r1[4] + r1[5];
      }
      const double val =
          ((1 - ay) * ((1 - ax) * a + ax * b) + ay * ((1 - ax) * cc + ax * d)) / channels;
      dst[u] = static_cast<std::uint8_t>(std::clamp(val + 0.5, 0.0, 255.0));
    }
  }
  return Status::Ok();
}

}  // namespace soi::fiducial
