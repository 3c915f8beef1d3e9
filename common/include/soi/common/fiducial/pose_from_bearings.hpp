// The cart's planar pose (x, y, heading) from bearings to points of mapped fiducials (their
// centres or their corners: Bearing::corner), the camera mounted at a known T_cart_camera (so
// its height is known). The four corners of one tag are enough for a fix, a weak one at range
// (the view angle comes from the tag's perspective only); two tags give a good one.
//  - closed form from a pair of points (the paper's triangulation): each bearing's elevation and
//    the known heights give the horizontal distance d_i, its azimuth the direction; the two
//    cart-frame points and the two mapped points fix heading and position (2-point rigid fit);
//  - every pair is a hypothesis scored by a robust cost over all bearings; the best is refined
//    by Levenberg-Marquardt (ceres::TinySolver, automatic derivatives) with a Huber loss on the
//    angular residuals; the covariance is the inverse Gauss-Newton information of the inliers,
//    inflated by the reduced chi-square when the fit is worse than the stated noise.
// Residual of a bearing: the predicted unit ray expressed in a tangent basis of the observed
// one, over its sigma (defined everywhere, including straight down the mirror axis).
// Holds its solver scratch: bound to one thread. The map is borrowed and must outlive it.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::fiducial {

struct PlanarPoseEstimate {
  geom::SE2d pose;                                       // T_world_cart
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of (x, y, theta)
  int inliers = 0;
  int outliers = 0;       // finite bearings rejected by the robust fit
  int non_finite = 0;     // bearings with NaN / inf or a zero direction, rejected
  double rms_sigmas = 0;  // RMS of the inliers' normalised residuals
};

struct PoseFromBearingsOptions {
  double huber_sigmas = 2.0;    // Huber threshold, in sigmas of the residual
  double outlier_sigmas = 6.0;  // residuals above this after the fit are outliers
  int max_iterations = 30;
  int max_pairs = 200;  // closed-form pair hypotheses tried
  // A fix whose horizontal 1-sigma exceeds this fraction of the mean range to its fiducials is
  // refused (weak geometry: the linearised covariance would not describe the error).
  double max_relative_sigma = 0.05;
  Status Validate() const;
};

// Normalised 2-vector residual of a bearing at cart pose xyt = (x - origin.x, y - origin.y,
// theta): the predicted unit ray in a tangent basis of the observed one, over sigma. Templated
// for Jets. The origin keeps the unknowns small far from the world origin.
template <typename T>
Eigen::Matrix<T, 2, 1> BearingResidual(const T* xyt, const geom::Vec3d& fiducial_world,
                                       const geom::SE3d& T_cart_camera,
                                       const geom::Vec3d& observed_dir, double sigma_rad,
                                       const geom::Vec2d& origin) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T dx = T(fiducial_world.x() - origin.x()) - xyt[0];
  const T dy = T(fiducial_world.y() - origin.y()) - xyt[1];
  const T c = cos(xyt[2]), s = sin(xyt[2]);
  const geom::Vec3<T> p_cart(c * dx + s * dy, -s * dx + c * dy, T(fiducial_world.z()));
  const geom::Vec3<T> p_cam = T_cart_camera.rotationMatrix().transpose().cast<T>() *
                              (p_cart - T_cart_camera.translation().cast<T>());
  const T n = sqrt(p_cam.squaredNorm() + T(1e-300));
  const geom::Vec3d b = observed_dir.normalized();
  // Tangent basis of the observed ray: the axis least aligned with it, made orthogonal.
  geom::Vec3d a = geom::Vec3d::Zero();
  int k = 0;
  b.cwiseAbs().minCoeff(&k);
  a[k] = 1;
  const geom::Vec3d e1 = (a - a.dot(b) * b).normalized();
  const geom::Vec3d e2 = b.cross(e1);
  Eigen::Matrix<T, 2, 1> r;
  r[0] = e1.cast<T>().dot(p_cam) / (n * T(sigma_rad));
  r[1] = e2.cast<T>().dot(p_cam) / (n * T(sigma_rad));
  return r;
}

// Closed form from two bearings to distinct points. kFailedPrecondition when a point is at the
// camera's height (no range from elevation), the pair coincides, or input is not finite.
Result<geom::SE2d> PoseFromBearingPair(const FiducialMap& map, const geom::SE3d& T_cart_camera,
                                       const Bearing& a, const Bearing& b);

class PoseFromBearings {
 public:
  PoseFromBearings(const FiducialMap& map, const geom::SE3d& T_cart_camera,
                   PoseFromBearingsOptions options = {});

  // Closed-form hypotheses, then refinement. kFailedPrecondition (saying how many usable
  // bearings there were) with fewer than two finite bearings to distinct mapped points or
  // when no pair gives a pose; kFailedPrecondition when the bearings leave the pose
  // unconstrained (singular information) or too weakly ("weak geometry", max_relative_sigma).
  Result<PlanarPoseEstimate> Estimate(std::span<const Bearing> bearings);
  // Refinement only, from `initial`; needs at least two usable bearings.
  Result<PlanarPoseEstimate> Refine(std::span<const Bearing> bearings, const geom::SE2d& initial);
  // The last fit refused as weak geometry (by Estimate or Refine since the last success), for
  // diagnosis only: roughly where the cart is when no fix comes.
  const std::optional<PlanarPoseEstimate>& last_refused() const { return last_refused_; }

 private:
  bool Usable(const Bearing& b) const;
  const FiducialMap* map_;
  geom::SE3d T_cart_camera_;
  PoseFromBearingsOptions options_;
  std::vector<Bearing> usable_;
  std::optional<PlanarPoseEstimate> last_refused_;
};

}  // namespace soi::fiducial
