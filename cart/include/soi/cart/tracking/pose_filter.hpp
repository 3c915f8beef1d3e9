// The live pose: an extended Kalman filter over the cart's planar pose (x, y, theta) and the
// wheels' travel scale (a slowly varying slip the bearings reveal; a white-noise model of a
// mean slip makes the filter overconfident, since that error adds up step after step). Wheel
// odometry predicts (exact arc per step, noise proportional to each wheel's travel); bearings to
// points of mapped fiducials (centres or corners) update (iterated, in information form, so any
// number of bearings costs a 3x3 solve), a tag's bearings gated together first by their
// Mahalanobis distance at the prediction; after the fit, a tag whose residuals the other tags
// contradict (a survey's blunder) is left out and the fit redone, while two tags remain. With
// accepted bearings to fewer than `min_fiducials` tags the frame is flagged kFlagFewFiducials, with
// none kFlagOdometryOnly; the covariance then grows with the odometry noise alone. Exposes
// T_world_camera with the 6x6 covariance the dataset's FrameRecord stores. Not thread-safe: one
// owner (the tracking thread) calls every method.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "soi/common/dataset/record.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::cart::tracking {

struct OdometryModel {
  double wheel_diameter_m = 0.165;
  double track_width_m = 0.40;
  // 1-sigma of each wheel's ground travel per step: fraction of the travel, plus a floor.
  double sigma_fraction = 0.02;
  double sigma_floor_m = 2e-5;
  // 1-sigma of slip common to both wheels (the cart moves less than the encoders say), as a
  // fraction of the travel, per step (white); a mean slip is the travel scale's business.
  double slip_sigma_fraction = 0.015;
  // The travel scale (ground travel / encoder travel: mean slip, tyre wear and load), estimated
  // as a fourth state from the bearings: its 1-sigma about 1 at Reset, and its random walk per
  // square root of metre travelled. travel_scale_sigma = 0 fixes the scale at 1.
  double travel_scale_sigma = 0.02;
  double travel_scale_walk = 0.002;
};

struct PoseFilterOptions {
  OdometryModel odometry;
  geom::SE3d T_cart_camera = geom::SE3d::Translation({0, 0, 1.6});
  double gate_chi2 = 13.8;  // 2 dof, 99.9 %
  int min_fiducials = 2;
  int iterations = 3;  // iterated EKF steps per update
  // A tag the others contradict (the fit's worst, with three or more tags in view) this many
  // times, and in at least half of the frames that could judge it, is not used any more: a
  // survey's blunder seen alone later would pull the pose as far as its error. 0: never.
  int distrust_after = 3;
  // Variances the planar model does not estimate, for the 6x6 camera covariance.
  double height_sigma_m = 0.005;
  double tilt_sigma_rad = 0.0035;
  Status Validate() const;
};

struct FilterUpdateStats {
  int accepted = 0;         // bearings
  int tags = 0;             // distinct tags among the accepted bearings
  int contradicted = 0;     // of the gated: bearings of a tag the other tags' fit contradicted
  int distrusted = 0;       // of the gated: bearings of a tag contradicted before (distrusted)
  int gated = 0;            // finite bearings rejected by the gate
  int non_finite = 0;       // NaN / inf / zero bearings, rejected
  int unknown = 0;          // bearings whose map index is out of range
  std::uint32_t flags = 0;  // dataset::FrameFlags for the frame
};

class PoseFilter {
 public:
  PoseFilter(const fiducial::FiducialMap& map, PoseFilterOptions options);

  // kInvalidArgument for a non-finite pose or a covariance that is not symmetric positive
  // definite.
  Status Reset(const geom::SE2d& pose, const Eigen::Matrix3d& covariance);
  // Wheel rotation since the last call, radians (positive rolls forward).
  Status PredictWheels(double left_rad, double right_rad);
  FilterUpdateStats Update(std::span<const fiducial::Bearing> bearings);

  const geom::SE2d& pose() const { return pose_; }
  // The pose's 3x3 block of the covariance (the travel scale marginalised out).
  const Eigen::Matrix3d& covariance() const { return cov_; }
  // Estimated ground travel per encoder travel, and its variance.
  double travel_scale() const { return scale_; }
  double travel_scale_variance() const { return cov4_(3, 3); }
  // Dead-reckoned pose from the wheels alone (what FrameRecord's odom_* fields hold).
  const geom::SE2d& odometry_pose() const { return odom_; }
  geom::SE3d CameraPose() const;
  // (x, y, z, rx, ry, rz), rotation-vector perturbation in the camera frame.
  Eigen::Matrix<double, 6, 6> CameraCovariance() const;
  // The prior the tracker wants for the next frame.
  fiducial::PosePrior Prior() const;
  // Writes position, orientation, covariance, odom_* and ORs the flags into `record`.
  void FillRecord(const FilterUpdateStats& stats, dataset::FrameRecord* record) const;

  const PoseFilterOptions& options() const { return options_; }
  // Map indices of the tags no longer used (PoseFilterOptions::distrust_after), in the order
  // they were given up; Reset keeps them (a blunder stays one).
  const std::vector<int>& distrusted_tags() const { return distrusted_tags_; }

 private:
  // Counts, per map index, the frames that could judge a tag and those that contradicted it.
  void Judge(int tag, bool contradicted);
  bool Distrusted(int tag) const;
  const fiducial::FiducialMap* map_;
  PoseFilterOptions options_;
  void SetCovariance(const Eigen::Matrix4d& P);

  geom::SE2d pose_;
  double scale_ = 1.0;
  Eigen::Matrix4d cov4_ = Eigen::Matrix4d::Identity();  // (x, y, theta, scale)
  Eigen::Matrix3d cov_ = Eigen::Matrix3d::Identity();   // cov4_'s pose block
  geom::SE2d odom_;
  std::vector<std::uint32_t> judged_, contradicted_;  // by map index
  std::vector<int> distrusted_tags_;
};

}  // namespace soi::cart::tracking
