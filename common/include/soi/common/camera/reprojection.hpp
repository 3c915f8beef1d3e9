// Reprojection of any camera model's image to cylindrical panoramas, planar perspective views
// and equirectangular images: per output pixel (MapPixel) and as remap tables for cv::remap.
//
// Output views are defined in the source camera's frame (z up). A view maps each output pixel
// to a ray direction; the source pixel is where the source model projects that direction. For
// the non-central model this uses the direction alone (the source projects a point 1000 km
// along it): it assumes the scene is far compared to the mirror size, i.e. it ignores the
// millimetres of parallax between the mirror points that see the same direction.
// Value types; a TargetView is immutable and safe to share between threads.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"

namespace soi::camera {

class TargetView {
 public:
  enum class Kind { kCylindrical, kEquirectangular, kPerspective };

  // 360-degree cylinder: column u at azimuth azimuth0 - 360 (u + 0.5) / width degrees (azimuth
  // from +x toward +y, so the panorama reads unmirrored from inside); row v linear in
  // tan(elevation) from max_elevation (top edge) to min_elevation (bottom edge), both in
  // (-90, 90) degrees.
  static Result<TargetView> Cylindrical(int width, int height, double min_elevation_deg,
                                        double max_elevation_deg, double azimuth0_deg = 0);
  // Equirectangular: azimuth as for the cylinder, row linear in elevation between
  // max_elevation (top) and min_elevation (bottom), in [-90, 90] degrees.
  static Result<TargetView> Equirectangular(int width, int height, double min_elevation_deg = -90,
                                            double max_elevation_deg = 90, double azimuth0_deg = 0);
  // Planar perspective view: OpenCV view frame (x right, y down, z forward), rotated into the
  // camera frame by R_cam_view; square pixels, principal point at the image centre,
  // horizontal field of view in (0, 180) degrees.
  static Result<TargetView> Perspective(int width, int height, double horizontal_fov_deg,
                                        const Eigen::Matrix3d& R_cam_view);
  // R_cam_view for a perspective view looking along azimuth / elevation (degrees) with the
  // image's up direction toward the camera's +z.
  static Eigen::Matrix3d LookAt(double azimuth_deg, double elevation_deg);

  Kind kind() const { return kind_; }
  int width() const { return width_; }
  int height() const { return height_; }
  // Unit direction (camera frame) of an output pixel; always succeeds inside the view.
  Eigen::Vector3d Direction(double u, double v) const;

 private:
  TargetView() = default;
  Kind kind_ = Kind::kCylindrical;
  int width_ = 0, height_ = 0;
  double az0_ = 0, a_ = 0, b_ = 0;  // azimuth offset; vertical mapping v -> a + b (v + 0.5)
  double focal_ = 0;
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
};

// Marker stored in both channels of a remap table for output pixels without a source.
inline constexpr float kInvalidRemap = -1.0e6f;

struct RemapTable {
  cv::Mat map;    // CV_32FC2 source pixel per output pixel (kInvalidRemap where invalid)
  cv::Mat valid;  // CV_8U: 255 where the source pixel exists, 0 elsewhere
};

// Source pixel seen by an output pixel: false when the direction is outside the source's
// field of view or lands outside [0, w-1] x [0, h-1] (where bilinear sampling has all four
// neighbours).
bool MapPixel(const CameraModel& source, const TargetView& view, const Eigen::Vector2d& out_px,
              Eigen::Vector2d* source_px);

// Table of MapPixel over the whole view (rows in parallel through cv::parallel_for_).
RemapTable BuildRemapTable(const CameraModel& source, const TargetView& view);

// Bilinear resampling of `image` through the table (cv::remap, INTER_LINEAR); invalid output
// pixels get `fill`.
cv::Mat ApplyRemap(const cv::Mat& image, const RemapTable& table,
                   const cv::Scalar& fill = cv::Scalar::all(0));

}  // namespace soi::camera
