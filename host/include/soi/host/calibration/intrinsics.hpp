// Intrinsic calibration: from corners of fiducials at surveyed positions seen at several cart
// positions, fit a camera model jointly with the poses (Ceres). The ideal paraboloid is fitted
// first from the problem's initial spec; the non-telecentric paraboloid and Mei's model start
// from it. Fiducials stay at their surveyed positions (the priors' means).
//
// Fiducials: by default free, each held to its surveyed pose by a robust (Cauchy) prior with the
// survey's sigmas, as in the bundle (a self-calibrating bundle): a tape measure off by a
// centimetre, or a misread tag, then costs the camera model nothing. `free_fiducials = false`
// holds them at the survey (for a target whose geometry is known exactly).
//
// Parameters held fixed, and why: max_field_angle_deg (a field limit, not an optical one);
// non-telecentric mirror_h (the mirror's manufactured size: it sets the metric scale of the
// non-centrality, which corner data determines only weakly) and offset_x/y/z (with every pose
// free they equal a shift of all poses); Mei's skew.
//
// CalibrateIntrinsics is a pure function of its arguments; thread-safe.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "soi/host/calibration/problem.hpp"

namespace soi::calib {

struct IntrinsicsOptions {
  // Models to fit, in order; "paraboloid" is always fitted first since the others start from it.
  std::vector<std::string> models = {"paraboloid", "paraboloid_nontelecentric", "mei"};
  // Used when the problem's spec is not a non-telecentric one (design values of the S1 mirror).
  double nominal_mirror_h = 0.0167;
  double nominal_pinhole_distance = 0.25;
  // Planar-motion prior on the poses (one free height, mirror axis vertical), as in
  // BundleOptions; 0 turns it off (free 6-DOF poses, e.g. for a hand-held target).
  double planar_weight = 1.0;
  double planar_sigma_height_m = 0.01;
  double planar_sigma_tilt_rad = 0.005;
  bool free_fiducials = true;
  double prior_loss_scale = 3.0;     // Cauchy scale of the survey prior, in its sigmas; 0: none
  double prior_outlier_sigma = 5.0;  // a tag moved further than this many sigmas is reported
  int max_iterations = 200;
  double function_tolerance = 1e-12;
  double parameter_tolerance = 1e-12;
  int num_threads = 2;
  bool compute_covariance = true;
  // Scale the covariance by the a-posteriori variance factor (chi^2 / dof) so that a wrong
  // detection sigma still gives honest standard deviations.
  bool scale_covariance_by_fit = true;

  // Called after each solver iteration of each model, on the calling thread. May be empty.
  std::function<void(const CostSample&)> on_iteration;

  Status Validate() const;  // kInvalidArgument naming the field
};

struct FittedParameter {
  std::string name;
  double value = 0;
  bool fitted = false;  // false: held fixed
  double sigma = 0;     // standard deviation (0 when fixed or when the covariance failed)
};

struct ModelFit {
  std::string model;
  camera::CameraSpec spec;  // the fitted camera
  bool converged = false;
  std::string message;  // Ceres' termination message, or why the fit failed
  double rms_px = 0;    // reprojection RMS over the corners used (per axis, pixels)
  double initial_rms_px = 0;
  int iterations = 0;
  double time_s = 0;
  int observations_used = 0;
  int observations_dropped = 0;  // outside the model's field at the start
  bool covariance_ok = false;
  std::string covariance_message;
  double variance_factor = 1;  // chi^2 / dof
  std::vector<FittedParameter> parameters;
  std::vector<SE3d> poses;           // fitted T_world_camera per frame
  std::vector<SE3d> fiducial_poses;  // fitted T_world_tag per fiducial (the survey if fixed)
  struct PriorOutlier {
    int fiducial = 0;  // index into CalibrationProblem::fiducials
    std::string family;
    int id = 0;
    double moved_m = 0;  // how far the fit put it from its surveyed position
  };
  std::vector<PriorOutlier> prior_outliers;
  std::vector<double> residuals_px;  // per used corner: |reprojection error|, pixels
  std::vector<CostSample> cost_history;
};

struct IntrinsicsResult {
  std::vector<ModelFit> fits;
  const ModelFit* Find(const std::string& model) const;
  // One line per model: RMS, iterations, time, and the parameters with their sigmas.
  std::string ComparisonTable() const;
};

// Throws std::invalid_argument on invalid options or an empty problem; a fit that fails is
// reported in its ModelFit (converged false, message).
IntrinsicsResult CalibrateIntrinsics(const CalibrationProblem& problem,
                                     const IntrinsicsOptions& options = {});

}  // namespace soi::calib
