// A small rectified perspective patch around a predicted fiducial: a virtual pinhole camera at
// the centre of projection; each patch pixel's ray is projected through the catadioptric camera
// model and the frame is sampled there (bilinear). Two aims: along a bearing (a square view of
// `fov` across), or with the image plane parallel to the tag's plane, so that the tag appears
// square and undistorted however obliquely it is seen (a homography of the tag plane). The
// patch shows the tag the right way round and with straight edges, which is what the AprilTag
// detector's edge fitting and decoding assume (a raw catadioptric frame is mirror-reversed and
// bends edges).
//
#pragma once

#include <cstdint>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"

namespace soi::fiducial {

// Virtual pinhole: the camera-frame ray (not unit length) through patch pixel (u, v) is
// ray_from_px * (u, v, 1); u runs right, v down. `centre_px` is where the aimed-at point lies.
struct PatchGeometry {
  Eigen::Matrix3d ray_from_px = Eigen::Matrix3d::Identity();
  int width = 0, height = 0;  // pixels
  geom::Vec2d centre_px = geom::Vec2d::Zero();
};

class PatchRectifier {
 public:
  explicit PatchRectifier(const camera::CameraModel& camera) : camera_(&camera) {}

  // A patch of `size` px covering `fov_rad` across, looking along `direction` (camera frame)
  // with `up` (camera frame, e.g. world up) towards the patch's top. False when the two are
  // parallel or not finite.
  static bool Aim(const geom::Vec3d& direction, const geom::Vec3d& up, double fov_rad, int size,
                  PatchGeometry* patch);
  // A `width` x `height` patch of a plane through `centre` (camera frame, metres): patch u runs
  // along `right`, v along `down` (orthonormal, in the plane), `metres_per_px` apart; `centre`
  // lies at the patch's middle. False for non-finite input, a degenerate frame, or a plane
  // through the centre of projection (seen edge-on).
  static bool AimAtPlane(const geom::Vec3d& centre, const geom::Vec3d& right,
                         const geom::Vec3d& down, double metres_per_px, int width, int height,
                         PatchGeometry* patch);

  // Samples `frame` (gray8 or rgb8; rgb is averaged to gray) into `out` (width * height bytes,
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

}  // namespace soi::fiducial
