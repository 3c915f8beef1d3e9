// The mirror's image circle, measured from captured frames, and a camera's field held inside it.
//
// A catadioptric frame is the mirror's image inside a dark surround (the housing, the lens
// mount). Which pixels carry the scene is a fact of the frames, not of the fitted model: a fit
// extrapolates its field limit (max_field_angle_deg) from corners seen well inside the rim, and a
// fit whose principal point trades against its tilt (the non-telecentric paraboloid does) puts
// that limit tens of pixels off the real rim. Every consumer of "valid pixels" (the compressor's
// mask, the renderer's source masks and omni views, the feature globalization) then mixes the
// housing into the scene. So the rim is measured here and the fit's field reduced until it lies
// inside it.
//
// Measurement: the per-pixel maximum of the luma over frames spread along a run (the scene moves,
// the housing does not), Otsu's threshold on it, the outermost inside-to-outside crossing along
// rays from the bright region's centroid (interior dark blobs, such as the camera's own
// reflection, are never crossed last), sub-pixel by linear interpolation, and a circle fitted to
// the crossings with trimming (a shadow or a clipped stretch of rim are outliers). Crossings at
// the image border are not rim points (a circle larger than the sensor is clipped there).
//
// Thread-safety: ImageCircleFinder is a plain value; the free functions are pure.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::calib {

struct ImageCircle {
  bool found = false;
  std::string why_not;  // when !found: what the frames showed and what a fit needs
  double cx = 0, cy = 0, radius_px = 0;
  double rms_px = 0;         // of the kept rim points from the circle
  int rim_points = 0;        // kept after trimming
  int rim_points_total = 0;  // crossings found (before trimming)
  int frames = 0;
  double threshold = 0;  // Otsu's, on the maximum image (0-255 luma)
};

struct ImageCircleOptions {
  int rays = 720;                   // azimuths scanned from the centroid
  double trim_sigmas = 3.0;         // rim points further than this (robust sigma) from the fit go
  int min_rim_points = 90;          // fewer: no circle (most of the rim off the sensor)
  double min_dark_fraction = 0.02;  // of the image: less dark surround than this, no rim to see
  double max_dark_ratio = 0.35;     // the surround's mean luma against the lit region's, at most
  double max_rms_px = 1.5;          // rim points further from their circle: not a circle
  Status Validate() const;          // kInvalidArgument naming the field
};

// Accumulates the per-pixel maximum luma of frames of one size.
class ImageCircleFinder {
 public:
  ImageCircleFinder(int width, int height);
  // kInvalidArgument for another size or format (gray8 or rgb8 expected).
  Status Add(image::ConstImageView frame);
  int frames() const { return frames_; }
  ImageCircle Fit(const ImageCircleOptions& options = {}) const;

 private:
  int width_, height_;
  int frames_ = 0;
  std::vector<std::uint8_t> max_;
};

// The circle of a capture run: up to `max_frames` frames spread evenly over the run, decoded and
// accumulated. Errors name the directory or frame that could not be read.
Result<ImageCircle> MeasureImageCircle(const std::filesystem::path& dataset_dir,
                                       int max_frames = 40, const ImageCircleOptions& options = {},
                                       const std::function<void(int, int)>& on_frame = {});

struct FieldLimit {
  double max_field_angle_deg = 0;  // what the spec now has
  double was_deg = 0;              // what it had
  bool reduced = false;
  // The largest distance, in pixels, by which the original field reached past the circle less
  // the margin (0 when it stayed inside).
  double overshoot_px = 0;
};

// Reduces `spec`'s max_field_angle_deg (bisection, 0.05 degree) until no pixel within the model's
// field lies outside the circle shrunk by margin_px (to half a pixel). Checked on a thin ring just
// outside that circle, which suffices for fields that are star-shaped about the circle's centre
// (every model here, once the centre is in its field). kInvalidArgument when the spec has no
// max_field_angle_deg, the circle is not found or the spec's image size differs from the one the
// circle was measured on; kFailedPrecondition when the circle's centre is outside the field or even
// a 5 degree field crosses the circle (a camera and circle that do not belong together).
Result<FieldLimit> LimitFieldToImageCircle(camera::CameraSpec* spec, const ImageCircle& circle,
                                           int image_width, int image_height,
                                           double margin_px = 2.0);

}  // namespace soi::calib
