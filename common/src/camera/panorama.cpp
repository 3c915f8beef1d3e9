#include "soi/common/camera/panorama.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace soi::camera {

namespace {

constexpr int kMaxSide = 16384;
constexpr double kDeg = M_PI / 180.0;

Eigen::Vector3d Direction(double azimuth_rad, double elevation_rad) {
  const double ce = std::cos(elevation_rad);
  return {ce * std::cos(azimuth_rad), ce * std::sin(azimuth_rad), std::sin(elevation_rad)};
}

// The camera pixel of a ray, when the model accepts it and it lands in the image.
std::optional<Eigen::Vector2d> ImageOf(const CameraModel& camera, const Eigen::Vector3d& ray) {
  Eigen::Vector2d px;
  if (!camera.Project(ray, &px)) return std::nullopt;
  if (!std::isfinite(px.x()) || !std::isfinite(px.y()) || !camera.InImage(px)) return std::nullopt;
  return px;
}

// One axis of a bilinear tap: the lower index in [0, n - 1], the step to the upper one (0 at
// the last index) and the upper weight in 1/256.
void AxisTap(double x, int n, std::int32_t* x0, std::uint8_t* d, std::uint16_t* w) {
  const double clamped = std::clamp(x, 0.0, static_cast<double>(n - 1));
  int i = static_cast<int>(std::floor(clamped));
  i = std::clamp(i, 0, n - 1);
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

Status PanoramaOptions::Validate() const {
  if (width < 1 || width > kMaxSide)
    return InvalidArgument("panorama width " + std::to_string(width) + ": expected 1.." +
                           std::to_string(kMaxSide));
  if (height < 1 || height > kMaxSide)
    return InvalidArgument("panorama height " + std::to_string(height) + ": expected 1.." +
                           std::to_string(kMaxSide));
  if (elevation_min_deg.has_value() != elevation_max_deg.has_value())
    return InvalidArgument(
        "panorama elevation_min_deg and elevation_max_deg: expected both or neither");
  if (elevation_min_deg) {
    const double lo = *elevation_min_deg, hi = *elevation_max_deg;
    if (!std::isfinite(lo) || lo < -90.0 || lo > 90.0)
      return InvalidArgument("panorama elevation_min_deg " + std::to_string(lo) +
                             ": expected a finite value in [-90, 90]");
    if (!std::isfinite(hi) || hi < -90.0 || hi > 90.0)
      return InvalidArgument("panorama elevation_max_deg " + std::to_string(hi) +
                             ": expected a finite value in [-90, 90]");
    if (!(lo < hi))
      return InvalidArgument("panorama elevation_min_deg " + std::to_string(lo) +
                             ": expected below elevation_max_deg " + std::to_string(hi));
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
      seen = ImageOf(camera, Direction(2.0 * M_PI * a / kAzimuths, el * kDeg)).has_value();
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
  if (camera.width() < 1 || camera.height() < 1)
    return InvalidArgument("panorama: camera image " + std::to_string(camera.width()) + "x" +
                           std::to_string(camera.height()) + ": expected a positive size");
  CylindricalPanorama p;
  p.width_ = options.width;
  p.height_ = options.height;
  p.source_width_ = camera.width();
  p.source_height_ = camera.height();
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
  p.taps_.assign(static_cast<std::size_t>(p.width_) * static_cast<std::size_t>(p.height_), Tap{});
  for (int r = 0; r < p.height_; ++r) {
    for (int c = 0; c < p.width_; ++c) {
      const std::optional<Eigen::Vector2d> px = ImageOf(camera, p.RayAt(c, r));
      if (!px) continue;
      Tap& t = p.taps_[static_cast<std::size_t>(r) * static_cast<std::size_t>(p.width_) +
                       static_cast<std::size_t>(c)];
      AxisTap(px->x(), p.source_width_, &t.x0, &t.dx, &t.wx);
      AxisTap(px->y(), p.source_height_, &t.y0, &t.dy, &t.wy);
      ++p.valid_;
    }
  }
  return p;
}

Eigen::Vector3d CylindricalPanorama::RayAt(int c, int r) const {
  const double az = 2.0 * M_PI * static_cast<double>(c) / width_;
  const double el = el_max_deg_ - (r + 0.5) * (el_max_deg_ - el_min_deg_) / height_;
  return Direction(az, el * kDeg);
}

std::optional<Eigen::Vector2d> CylindricalPanorama::SourceAt(int c, int r) const {
  const Tap& t = TapAt(c, r);
  if (t.x0 < 0) return std::nullopt;
  return Eigen::Vector2d(t.x0 + t.wx / 256.0, t.y0 + t.wy / 256.0);
}

Status CylindricalPanorama::Unwrap(image::ConstImageView src, image::Image* out) const {
  if (src.format != image::PixelFormat::kGray8 && src.format != image::PixelFormat::kRgb8)
    return InvalidArgument(std::string("panorama source format ") +
                           image::PixelFormatName(src.format) + ": expected gray8 or rgb8");
  if (src.data == nullptr || src.width != source_width_ || src.height != source_height_)
    return InvalidArgument("panorama source image " + std::to_string(src.width) + "x" +
                           std::to_string(src.height) + ": expected the camera's " +
                           std::to_string(source_width_) + "x" + std::to_string(source_height_));
  const int ch = image::Channels(src.format);
  if (src.stride < static_cast<std::size_t>(src.width) * static_cast<std::size_t>(ch))
    return InvalidArgument("panorama source stride " + std::to_string(src.stride) +
                           ": expected at least width x channels");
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

Result<image::Image> CylindricalPanorama::Unwrap(image::ConstImageView src) const {
  image::Image out;
  SOI_RETURN_IF_ERROR(Unwrap(src, &out));
  return out;
}

}  // namespace soi::camera
