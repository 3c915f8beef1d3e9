// RayRemap: resamples a camera image into an image whose every pixel looks along a ray of its
// own (a cylindrical panorama, an equirectangular image, a pinhole cube face), through a lookup
// table computed once from the camera model. Bilinear with weights in 1/256 (the half-pixel
// border of the source repeats its edge pixels); a pixel without a ray, or whose ray the model
// rejects or that lands outside the image, is black.
//
// Immutable after construction: every const member is safe to call from several threads.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::camera {

inline constexpr int kMaxRemapSide = 16384;

// The pixel a camera-frame ray lands on, when the model accepts it and it is in the image.
std::optional<Eigen::Vector2d> ImageOfRay(const CameraModel& camera, const Eigen::Vector3d& ray);

class RayRemap {
 public:
  // One output pixel's source: the top-left tap (x0, y0), the steps to the right and lower
  // taps (0 at the image's last column / row) and their weights in 1/256. x0 < 0 marks a pixel
  // with no source (black).
  struct Tap {
    std::int32_t x0 = -1;
    std::int32_t y0 = -1;
    std::uint8_t dx = 0;   // 0 or 1
    std::uint8_t dy = 0;   // 0 or 1
    std::uint16_t wx = 0;  // 0 .. 256
    std::uint16_t wy = 0;  // 0 .. 256
  };
  // The camera-frame ray of output pixel (c, r), or nullopt for a pixel left black.
  using RayOf = std::function<std::optional<Eigen::Vector3d>(int c, int r)>;

  // Builds the table (width x height projections). InvalidArgument on a size outside
  // 1..kMaxRemapSide or a camera without pixels.
  static Result<RayRemap> Create(const CameraModel& camera, int width, int height,
                                 const RayOf& ray_of);

  int width() const { return width_; }
  int height() const { return height_; }
  int source_width() const { return source_width_; }
  int source_height() const { return source_height_; }
  std::size_t valid_pixels() const { return valid_; }  // output pixels with a source

  const Tap& TapAt(int c, int r) const {
    return taps_[static_cast<std::size_t>(r) * static_cast<std::size_t>(width_) +
                 static_cast<std::size_t>(c)];
  }
  // The source position the tap of (c, r) samples: (x0 + wx / 256, y0 + wy / 256); nullopt
  // for a black pixel.
  std::optional<Eigen::Vector2d> SourceAt(int c, int r) const;

  // Resamples a kGray8 or kRgb8 image of the camera's size into `out` (reset to width x height
  // in the source's format, reusing its buffer). InvalidArgument on another size or format.
  Status Apply(image::ConstImageView src, image::Image* out) const;
  Result<image::Image> Apply(image::ConstImageView src) const;

 private:
  RayRemap() = default;
  int width_ = 0, height_ = 0;
  int source_width_ = 0, source_height_ = 0;
  std::size_t valid_ = 0;
  std::vector<Tap> taps_;
};

}  // namespace soi::camera
