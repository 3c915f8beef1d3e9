// CylindricalPanorama: unwraps a catadioptric (or any) camera image into a cylindrical
// panorama through a lookup table computed once from the camera model (a RayRemap).
//
// Output geometry (camera frame of camera_model.hpp: z up along the mirror axis, x forward on
// the cart when the camera is mounted without rotation):
//  - column c looks at azimuth phi = 2 pi c / width, phi = atan2(y, x): column 0 is +x, and
//    azimuth grows with the column, counter-clockwise seen from above (+x, then +y, ...);
//  - row r looks at elevation el = el_max - (r + 0.5) (el_max - el_min) / height above the
//    horizon (z = 0): row 0 is the top of the range, the last row its bottom;
//  - the ray of (c, r) is (cos el cos phi, cos el sin phi, sin el); its source is
//    CameraModel::Project of that ray, sampled bilinearly (the half-pixel border of the image
//    repeats its edge pixels). A ray the model rejects or that lands outside the image is black.
// The elevation range, when not given, is what the camera sees (ElevationRangeOf: elevations
// at which some azimuth projects into the image, sampled every 0.25 deg), clipped to
// [kDefaultElevationMinDeg, kDefaultElevationMaxDeg]; a camera that sees none of it gets the
// clip range (an all-black panorama). For the ideal paraboloid the mirror sees elevations up
// to max_field_angle_deg - 90 (0 deg, the horizon, by default).
//
// Immutable after construction: every const member is safe to call from several threads.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/ray_remap.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::camera {

inline constexpr double kDefaultElevationMinDeg = -30.0;
inline constexpr double kDefaultElevationMaxDeg = 60.0;

struct PanoramaOptions {
  int width = 1024;  // 1 .. 16384
  int height = 256;  // 1 .. 16384
  // Both set, or both unset (derived from the camera, see the file comment).
  std::optional<double> elevation_min_deg;
  std::optional<double> elevation_max_deg;

  // Ok, or InvalidArgument naming the field: sizes in range; elevations finite, within
  // [-90, 90], min < max, both or neither given.
  Status Validate() const;
};

// The elevations (degrees) the camera sees, sampled every `step_deg` from -90 to 90 with 64
// azimuths per elevation; nullopt when no sampled ray lands in the image.
struct ElevationRange {
  double min_deg = 0;
  double max_deg = 0;
};
std::optional<ElevationRange> ElevationRangeOf(const CameraModel& camera, double step_deg = 0.25);

class CylindricalPanorama {
 public:
  using Tap = RayRemap::Tap;

  // Builds the table (width x height projections). InvalidArgument on invalid options or a
  // camera without pixels.
  static Result<CylindricalPanorama> Create(const CameraModel& camera,
                                            const PanoramaOptions& options = {});
  static Result<CylindricalPanorama> Create(const CameraSpec& spec,
                                            const PanoramaOptions& options = {});

  int width() const { return remap_->width(); }
  int height() const { return remap_->height(); }
  int source_width() const { return remap_->source_width(); }
  int source_height() const { return remap_->source_height(); }
  double elevation_min_deg() const { return el_min_deg_; }
  double elevation_max_deg() const { return el_max_deg_; }
  // Output pixels with a source.
  std::size_t valid_pixels() const { return remap_->valid_pixels(); }

  // The unit ray direction (camera frame) of output pixel (c, r).
  Eigen::Vector3d RayAt(int c, int r) const;
  const Tap& TapAt(int c, int r) const { return remap_->TapAt(c, r); }
  // The source position (pixel coordinates) the tap of (c, r) samples: (x0 + wx / 256,
  // y0 + wy / 256); nullopt for a black pixel.
  std::optional<Eigen::Vector2d> SourceAt(int c, int r) const { return remap_->SourceAt(c, r); }

  // Unwraps a kGray8 or kRgb8 image of the camera's size into `out` (reset to width x height
  // in the source's format, reusing its buffer). InvalidArgument on another size or format.
  Status Unwrap(image::ConstImageView src, image::Image* out) const {
    return remap_->Apply(src, out);
  }
  Result<image::Image> Unwrap(image::ConstImageView src) const { return remap_->Apply(src); }

 private:
  CylindricalPanorama() = default;
  int width_ = 0, height_ = 0;  // the output size, for RayAt
  double el_min_deg_ = 0, el_max_deg_ = 0;
  std::optional<RayRemap> remap_;
};

}  // namespace soi::camera
