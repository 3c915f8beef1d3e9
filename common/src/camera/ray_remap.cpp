#include "soi/common/camera/ray_remap.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace soi::camera {

namespace {

// One axis of a bilinear tap: the lower index in [0, n - 1], the step to the upper one (0 at
// the last index) and the upper weight in 1/256.
void AxisTap(double x, int n, std::int32_t* x0, std::uint8_t* d, std::uint16_t* w) {
  const double clamped = std::clamp(x, 0.0, static_cast<double>(n - 1));
  int i = std::clamp(static_cast<int>(std::floor(clamped)), 0, n - 1);
  double frac = clamped - i;
  if (i >= n - 1) {
    i = n - 1;
    frac = 0.0;
  }
  *x0 = i;
  *d = i < n - 1 ? 1 : 0;
  *w = static_cast<std::uint16_t>(std::clamp(std::lround(frac * 256.0), 0L, 256L));
}

}  // namespace

std::optional<Eigen::Vector2d> ImageOfRay(const CameraModel& camera, const Eigen::Vector3d& ray) {
  Eigen::Vector2d px;
  if (!ray.allFinite() || !camera.Project(ray, &px)) return std::nullopt;
  if (!std::isfinite(px.x()) || !std::isfinite(px.y()) || !camera.InImage(px)) return std::nullopt;
  return px;
}

Result<RayRemap> RayRemap::Create(const CameraModel& camera, int width, int height,
                                  const RayOf& ray_of) {
  if (width < 1 || width > kMaxRemapSide || height < 1 || height > kMaxRemapSide) {
    return InvalidArgument("remap output " + std::to_string(width) + "x" + std::to_string(height) +
                           ": expected 1.." + std::to_string(kMaxRemapSide) + " per side");
  }
  if (camera.width() < 1 || camera.height() < 1) {
    return InvalidArgument("remap: camera image " + std::to_string(camera.width()) + "x" +
                           std::to_string(camera.height()) + ": expected a positive size");
  }
  RayRemap m;
  m.width_ = width;
  m.height_ = height;
  m.source_width_ = camera.width();
  m.source_height_ = camera.height();
  m.taps_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), Tap{});
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      const std::optional<Eigen::Vector3d> ray = ray_of(c, r);
      if (!ray) continue;
      const std::optional<Eigen::Vector2d> px = ImageOfRay(camera, *ray);
      if (!px) continue;
      Tap& t = m.taps_[static_cast<std::size_t>(r) * static_cast<std::size_t>(width) +
                       static_cast<std::size_t>(c)];
      AxisTap(px->x(), m.source_width_, &t.x0, &t.dx, &t.wx);
      AxisTap(px->y(), m.source_height_, &t.y0, &t.dy, &t.wy);
      ++m.valid_;
    }
  }
  return m;
}

std::optional<Eigen::Vector2d> RayRemap::SourceAt(int c, int r) const {
  const Tap& t = TapAt(c, r);
  if (t.x0 < 0) return std::nullopt;
  return Eigen::Vector2d(t.x0 + t.wx / 256.0, t.y0 + t.wy / 256.0);
}

Status RayRemap::Apply(image::ConstImageView src, image::Image* out) const {
  if (src.format != image::PixelFormat::kGray8 && src.format != image::PixelFormat::kRgb8) {
    return InvalidArgument(std::string("remap source format ") +
                           image::PixelFormatName(src.format) + ": expected gray8 or rgb8");
  }
  if (src.data == nullptr || src.width != source_width_ || src.height != source_height_) {
    return InvalidArgument("remap source image " + std::to_string(src.width) + "x" +
                           std::to_string(src.height) + ": expected the camera's " +
                           std::to_string(source_width_) + "x" + std::to_string(source_height_));
  }
  const int ch = image::Channels(src.format);
  if (src.stride < static_cast<std::size_t>(src.width) * static_cast<std::size_t>(ch)) {
    return InvalidArgument("remap source stride " + std::to_string(src.stride) +
                           ": expected at least width x channels");
  }
  SOI_RETURN_IF_ERROR(out->Reset(width_, height_, src.format));
  for (int r = 0; r < height_; ++r) {
    std::uint8_t* dst = out->row(r);
    const Tap* tap = &taps_[static_cast<std::size_t>(r) * static_cast<std::size_t>(width_)];
    for (int c = 0; c < width_; ++c, ++tap, dst += ch) {
      if (tap->x0 < 0) {
        std::fill(dst, dst + ch, std::uint8_t{0});
        continue;
      }
      const std::uint8_t* p0 = src.row(tap->y0) + static_cast<std::size_t>(tap->x0) * ch;
      const std::uint8_t* p1 = p0 + static_cast<std::size_t>(tap->dy) * src.stride;
      const int dx = tap->dx * ch;
      const std::uint32_t wx = tap->wx, wy = tap->wy;
      const std::uint32_t w00 = (256 - wx) * (256 - wy), w10 = wx * (256 - wy),
                          w01 = (256 - wx) * wy, w11 = wx * wy;
      for (int k = 0; k < ch; ++k) {
        const std::uint32_t v = w00 * p0[k] + w10 * p0[k + dx] + w01 * p1[k] + w11 * p1[k + dx];
        dst[k] = static_cast<std::uint8_t>((v + 32768) >> 16);
      }
    }
  }
  return Status::Ok();
}

Result<image::Image> RayRemap::Apply(image::ConstImageView src) const {
  image::Image out;
  SOI_RETURN_IF_ERROR(Apply(src, &out));
  return out;
}

}  // namespace soi::camera
