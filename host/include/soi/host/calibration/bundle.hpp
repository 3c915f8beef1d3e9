// Bundle adjustment over per-frame camera poses and fiducial (tag) poses with fixed intrinsics.
//
// Residuals: corner reprojection (robust loss, in units of the detection sigma); a planar-motion
// prior (camera at one free height with its mirror axis vertical, weight adjustable, 0 = off);
// wheel odometry between consecutive frames (planar motion of frame i+1 in frame i; the camera
// is taken to sit on the cart's vertical axis with its x axis forward); the operator's
// tape-measured tag poses.
//
// Gauge: kFiducialPriors anchors the world frame by the tag priors alone (every block free);
// kFirstPose also holds frame 0 at its initial pose (the world frame of the run's start).
// Both leave no free direction as long as some fiducial has a prior.
//
// Strategies: kJoint solves everything at once; kAlternation is the paper's: the poses from the
// fiducials (tags held; with the odometry and planar factors that link the poses), then the
// fiducials from a sparse subset of about `alternation_pose_fraction` of the poses, chosen for
// conditioning (spread over the run and over each tag's viewing directions and distances), the
// subset's poses adjusted with the tags; repeated until a round lowers the joint cost by less
// than `alternation_cost_tolerance` (relative) and moves no camera by more than
// `alternation_change_tolerance_m`, or `alternation_rounds` is reached. The other 90 % of the
// poses never enter the fiducial step. The cost history of both strategies is the joint
// objective, so they compare.
//
// BundleAdjust is a pure function of its arguments; thread-safe.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "soi/host/calibration/problem.hpp"

namespace soi::calib {

enum class BundleStrategy { kJoint, kAlternation };
enum class LinearSolver { kAuto, kDenseSchur, kSparseSchur, kIterativeSchur };
enum class RobustLoss { kNone, kHuber, kCauchy };
enum class Gauge { kFiducialPriors, kFirstPose };

const char* BundleStrategyName(BundleStrategy s);
const char* LinearSolverName(LinearSolver s);
// Parses "joint" / "alternation", "auto" / "dense_schur" / ..., "none" / "huber" / "cauchy".
// By name; kInvalidArgument listing the names it takes.
Result<BundleStrategy> ParseBundleStrategy(const std::string& name);
Result<LinearSolver> ParseLinearSolver(const std::string& name);
Result<RobustLoss> ParseRobustLoss(const std::string& name);

// One round of the alternation (round 0: the first pose step from the start).
struct AlternationRound {
  int round = 0;
  double time_s = 0;             // since the start of the run
  double cost = 0;               // the joint objective after the round
  double max_pose_change_m = 0;  // the largest camera displacement in the round
  double max_fiducial_change_m = 0;
};

struct BundleOptions {
  BundleStrategy strategy = BundleStrategy::kJoint;
  // kAuto: DENSE_SCHUR up to dense_schur_max_frames, SPARSE_SCHUR up to
  // sparse_schur_max_frames, ITERATIVE_SCHUR with SCHUR_JACOBI above.
  LinearSolver linear_solver = LinearSolver::kAuto;
  int dense_schur_max_frames = 150;
  int sparse_schur_max_frames = 4000;
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale = 3.0;  // in units of the detection sigma
  Gauge gauge = Gauge::kFiducialPriors;
  bool fit_fiducials = true;
  // The surveyed tag poses' prior: robust (a mis-recorded tag gives way to the images), scale in
  // units of the survey's sigmas; a tag the solve moves more than prior_outlier_sigma sigmas from
  // its surveyed position is reported (BundleSummary::prior_outliers).
  RobustLoss prior_loss = RobustLoss::kCauchy;
  double prior_loss_scale = 3.0;
  double prior_outlier_sigma = 5.0;

  double planar_weight = 1.0;  // multiplies the planar prior's residuals; 0 turns it off
  double planar_sigma_height_m = 0.01;
  double planar_sigma_tilt_rad = 0.005;

  bool use_odometry = true;
  double odometry_sigma_fraction = 0.02;  // of the distance travelled between the two frames
  double odometry_sigma_min_m = 0.002;
  double odometry_sigma_rad_per_m = 0.02;
  double odometry_sigma_min_rad = 0.002;

  int max_iterations = 50;
  double function_tolerance = 1e-7;
  int num_threads = 2;

  int alternation_rounds = 30;  // at most
  double alternation_pose_fraction = 0.1;
  double alternation_cost_tolerance = 1e-5;
  double alternation_change_tolerance_m = 1e-4;

  // Frames whose marginal 6x6 covariance is computed, spread over the run: 0 none, -1 all.
  int covariance_frames = 20;

  // Called after each solver iteration (joint) or half step (alternation), on the calling
  // thread; for progress displays. May be empty.
  std::function<void(const CostSample&)> on_iteration;
  // Alternation only: called after each round with the estimate so far (T_world_camera per
  // frame, T_world_tag per fiducial), on the calling thread; for error-per-round figures.
  std::function<void(const AlternationRound&, const std::vector<SE3d>& poses,
                     const std::vector<SE3d>& fiducials)>
      on_round;

  Status Validate() const;  // kInvalidArgument naming the field
};

// Marginal covariance of one frame's pose: (x, y, z, rx, ry, rz), position in the world frame
// (m), rotation a rotation-vector perturbation in the camera frame (rad), as the dataset's
// FrameRecord::covariance.
struct PoseCovariance {
  int frame = 0;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

// Marginal covariance of one fitted fiducial's centre in the world frame (m^2).
struct FiducialCovariance {
  int fiducial = 0;
  Eigen::Matrix3d position = Eigen::Matrix3d::Zero();
};

// A fiducial whose surveyed position the images contradict.
struct PriorOutlier {
  int fiducial = 0;  // index into CalibrationProblem::fiducials
  std::string family;
  int id = 0;
  double moved_m = 0;  // from the surveyed position to the solved one
  double sigmas = 0;   // moved_m over the survey's sigma
};

struct BundleSummary {
  BundleStrategy strategy = BundleStrategy::kJoint;
  std::string linear_solver;  // what ran ("SPARSE_SCHUR", ...)
  bool usable = false;        // the estimate is finite and the solver did not fail
  bool converged = false;
  std::string message;
  int frames = 0, fiducials = 0, observations = 0;
  int frames_unconstrained = 0;  // no corners and no odometry link: held at the start
  int fiducials_unobserved = 0;  // held at the prior
  int observations_dropped = 0;  // outside the camera's field at the start
  RejectedCounts rejected;       // copied from the problem
  double initial_cost = 0, final_cost = 0;
  double initial_rms_px = 0, rms_px = 0;  // reprojection, per axis
  int iterations = 0;
  double time_s = 0;
  double covariance_time_s = 0;
  std::vector<CostSample> cost_history;
  std::vector<AlternationRound> rounds;  // alternation only
  int fiducial_step_frames = 0;          // alternation: frames the fiducial step uses
  bool covariance_ok = false;
  std::string covariance_message;
  std::vector<PoseCovariance> covariances;
  std::vector<FiducialCovariance> fiducial_covariances;  // with the poses' (covariance_frames)
  std::vector<PriorOutlier> prior_outliers;

  std::string BriefReport() const;
  std::string PriorOutlierReport() const;  // "; 1 fiducial(s) disagree ...: tag36h11 3 (...)"
};

struct BundleResult {
  std::vector<SE3d> poses;           // T_world_camera per frame
  std::vector<SE3d> fiducials;       // T_world_tag per fiducial
  double camera_height_m = 0;        // the planar prior's height
  std::vector<double> residuals_px;  // per used corner, |reprojection error|
  BundleSummary summary;
};

// Throws std::invalid_argument for invalid options, a camera spec that does not build, or an
// empty problem. A solve that fails is reported in the summary (usable false, message).
BundleResult BundleAdjust(const CalibrationProblem& problem, const BundleOptions& options = {});

}  // namespace soi::calib
