// The error model of a capture run (`soi error-model`, docs/error-model.md): the per-image pose
// error bound (error_model.hpp) of every frame with a pose, the records' live poses or a bundle
// adjustment's poses and fiducials, written as DIR/error_model.json, a map DIR/error_model.svg
// (the path coloured by bound, the fiducials) and a report DIR/error_model.html. With the true
// position of each frame (the simulator's truth log), the true error beside each bound and the
// figures that say whether the bound is conservative and how tight.
//
// The command line parses into ErrorModelRunOptions and prints the summary; the work, its
// progress and its files are here. Not thread-safe; one run uses `threads` workers.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "soi/common/core/progress.hpp"
#include "soi/common/core/status.hpp"
#include "soi/host/errormodel/error_model.hpp"

namespace soi::errormodel {

// How a frame's bound is found: `kRegion`, the paper's feasible region under hard bounds on
// every detection and fiducial (error_model.hpp); `kCovariance`, the bundle's marginal
// covariance of the pose (`soi bundle --covariance-frames -1`), which propagates the measured
// corner residuals and the fiducials' joint uncertainty (the survey's sigmas as priors, the
// common datum counted once) through the pose solve, scaled to `covariance_coverage` of a 2-D
// Gaussian: bound = k sqrt(largest eigenvalue of the horizontal block), k = sqrt(-2 ln(1 - p)).
enum class BoundMethod { kRegion, kCovariance };
Result<BoundMethod> ParseBoundMethod(const std::string& name);
const char* BoundMethodName(BoundMethod m);

struct ErrorModelRunOptions {
  std::string dataset;     // capture dataset directory
  std::string out;         // output directory (created)
  std::string poses;       // bundle.json: its poses and fiducials; empty: live poses
  std::string intrinsics;  // intrinsics.json; empty: the dataset's camera
  std::string model = "paraboloid_nontelecentric";  // which fit of `intrinsics`
  // Unset: 1 px, or with `poses` the bundle's 99.9th percentile corner residual.
  std::optional<double> pixel_bound_px;
  std::optional<double> fiducial_bound_m;     // unset: 0.01 m
  BoundMethod method = BoundMethod::kRegion;  // kCovariance needs `poses` with covariances
  double covariance_coverage = 0.999;
  int step = 1;  // every step-th frame
  int threads = 2;
  // The true camera position (world x, y) at a capture time in seconds; empty: no truth.
  std::function<Vec2d(double t_s)> true_position;
  // Where the lines that say which bounds were chosen go (before the long work); none if empty.
  std::function<void(std::string_view line)> log;
  ProgressOutput progress = ProgressOutput::Stderr();

  Status Validate() const;  // Ok, or InvalidArgument naming the field
};

struct ErrorModelRunSummary {
  std::size_t frames = 0, bounded = 0;
  double pixel_bound_px = 0, fiducial_bound_m = 0;
  std::string pixel_bound_source, fiducial_bound_source;
  std::string method;     // BoundMethodName
  double diagonal_m = 0;  // of the bounding box of the path and the fiducials
  double bound_min_m = 0, bound_median_m = 0, bound_p95_m = 0, bound_max_m = 0;
  std::size_t with_truth = 0;          // bounded frames with a true error
  double true_error_within_bound = 0;  // fraction of with_truth
  double bound_over_true_error_median = 0;
  double bound_time_s = 0;  // finding the bounds (the covariance's propagation is the bundle's)
  std::string json_path, svg_path, html_path;
};

Result<ErrorModelRunSummary> RunErrorModel(const ErrorModelRunOptions& options);

}  // namespace soi::errormodel
