// A small rectified perspective patch around a predicted bearing: a virtual pinhole camera at
// the centre of projection looks along the bearing; each patch pixel's ray is projected through
// the catadioptric camera model and the frame is sampled there (bilinear). The patch shows the
// tag the right way round and with straight edges, which is what the AprilTag detector's edge
// fitting and decoding assume (a raw catadioptric frame is mirror-reversed and bends edges).
//
// Bound to one thread (it owns its scratch rows); the camera is borrowed and must outlive it.
#pragma once

#include <cstdint>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"

namespace soi::cart::tracking {

// Virtual pinhole: x right, y down, z along the bearing (camera-frame axes as columns).
struct PatchGeometry {
  Eigen::Matrix3d R_cam_patch = Eigen::Matrix3d::Identity();
  double focal_px = 1;
  int size = 0;  // square patch, pixels
  double centre() const { return 0.5 * (size - 1); }
};

class PatchRectifier {
 public:
  explicit PatchRectifier(const camera::CameraModel& camera) : camera_(&camera) {}

  // A patch of `size` px covering `fov_rad` across, looking along `direction` (camera frame)
  // with `up` (camera frame, e.g. world up) towards the patch's top. False when the two are
  // parallel or not finite.
  static bool Aim(const geom::Vec3d& direction, const geom::Vec3d& up, double fov_rad, int size,
                  PatchGeometry* patch);

  // Samples `frame` (gray8 or rgb8; rgb is averaged to gray) into `out` (size * size bytes,
  // row-major). Patch pixels whose rays leave the model's field of view or the image are 0.
  // kInvalidArgument for an unsupported pixel format or a patch without pixels.
  Status Rectify(const image::ConstImageView& frame, const PatchGeometry& patch,
                 std::uint8_t* out) const;

  // Full-frame pixel of a patch pixel (false outside the model's field of view).
  bool PatchToImage(const PatchGeometry& patch, const geom::Vec2d& patch_px,
                    geom::Vec2d* image_px) const;
  // Unit ray (camera frame) through a patch pixel.
  static geom::Vec3d PatchRay(const PatchGeometry& patch, const geom::Vec2d& patch_px);

 private:
  const camera::CameraModel* camera_;
};

}  // namespace soi::cart::tracking
