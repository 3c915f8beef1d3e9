#include "soi/cart/tracking/patch_rectifier.hpp"

#include <algorithm>
#include <cmath>

namespace soi::cart::tracking {

bool PatchRectifier::Aim(const geom::Vec3d& direction, const geom::Vec3d& up, double fov_rad,
                         int size, PatchGeometry* patch) {
  if (!direction.allFinite() || !up.allFinite() || size <= 0 || !(fov_rad > 0) || fov_rad >= 3.0) {
    return false;
  }
  const geom::Vec3d z = direction.normalized();
  geom::Vec3d down = -(up - up.dot(z) * z);  // patch y points down the image
  if (down.norm() < 1e-6) return false;
  down.normalize();
  const geom::Vec3d x = down.cross(z);  // right-handed: x = y cross z
  patch->R_cam_patch.col(0) = x;
  patch->R_cam_patch.col(1) = down;
  patch->R_cam_patch.col(2) = z;
  patch->size = size;
  patch->focal_px = 0.5 * size / std::tan(0.5 * fov_rad);
  return true;
}

geom::Vec3d PatchRectifier::PatchRay(const PatchGeometry& patch, const geom::Vec2d& patch_px) {
  const geom::Vec3d p((patch_px.x() - patch.centre()) / patch.focal_px,
                      (patch_px.y() - patch.centre()) / patch.focal_px, 1.0);
  return (patch.R_cam_patch * p).normalized();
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
  if (patch.size <= 0 || frame.empty()) {
    return InvalidArgument("patch rectifier: empty patch or frame");
  }
  const int channels = frame.format == image::PixelFormat::kRgb8 ? 3 : 1;
  const int n = patch.size;
  const double c = patch.centre();
  const double inv_f = 1.0 / patch.focal_px;
  const double max_x = frame.width - 1, max_y = frame.height - 1;
  for (int v = 0; v < n; ++v) {
    // Row start and step of the (unnormalised) ray; Project only needs the direction.
    const geom::Vec3d row0 = patch.R_cam_patch * geom::Vec3d(-c * inv_f, (v - c) * inv_f, 1.0);
    const geom::Vec3d step = patch.R_cam_patch.col(0) * inv_f;
    std::uint8_t* dst = out + static_cast<std::size_t>(v) * static_cast<std::size_t>(n);
    for (int u = 0; u < n; ++u) {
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
      double a, b, cc, d;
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

}  // namespace soi::cart::tracking
