// Synthetic calibration problems with ground truth, for the calibration tests and benchmark:
// a zigzag walk over a scene's walkable floor (camera at a fixed height, mirror axis vertical),
// tag corners projected through a true camera with visibility (walls, facing, field, image,
// footprint), Gaussian pixel noise, tape-measure errors on the fiducial priors and odometry
// with drift. No rendering: the detections are the projections plus noise.
// Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "soi/common/scene/scene.hpp"
#include "soi/host/calibration/problem.hpp"

namespace soi::calib::testing {

enum class InitialPose { kLivePose, kOdometry };

struct SyntheticOptions {
  std::filesystem::path scene_file;
  camera::CameraSpec true_camera;   // projects the corners
  camera::CameraSpec start_camera;  // the problem's camera (empty model: the true one)
  int frames = 200;
  double camera_height_m = 1.6;
  double line_spacing_m = 0.4;  // between zigzag lines
  double step_m = 0.1;          // between frames along a line
  double pixel_sigma = 0.5;
  double prior_error_max_m = 0.10;  // tape-measure error: uniform magnitude, random direction
  double prior_rotation_error_rad = 0.01;
  double prior_sigma_position_m = 0.05;
  double prior_sigma_rotation_rad = 0.03;
  InitialPose initial = InitialPose::kLivePose;
  double live_pose_sigma_m = 0.05;  // initial pose noise for kLivePose
  double live_pose_sigma_rad = 0.02;
  double odometry_fraction = 0.01;   // sigma of travel per metre
  double odometry_rad_per_m = 0.01;  // sigma of heading per metre
  double max_range_m = 8.0;
  double max_view_angle_deg = 75.0;
  double min_footprint_px = 6.0;
  // Non-finite detections appended (they must be rejected and counted).
  int non_finite_detections = 0;
  // Outlier detections: this fraction of the tags seen has all four corners moved by one offset
  // of uniform length in [outlier_min_px, outlier_max_px] (a reflection, a misplaced quad).
  // Drawn from a stream of their own, so the other draws stay those of the same seed without.
  double outlier_fraction = 0;
  double outlier_min_px = 5, outlier_max_px = 40;
  std::uint64_t seed = 1;
};

struct SyntheticData {
  CalibrationProblem problem;
  std::vector<SE3d> true_poses;  // T_world_camera
  std::vector<SE3d> true_tags;   // T_world_tag, same order as problem.fiducials
  int non_finite_added = 0;
  int outliers_added = 0;  // detections (4 corners each)
};

// Fails when the scene does not load or the walk has no walkable point.
Result<SyntheticData> MakeSynthetic(const SyntheticOptions& options);
// Problem from explicit poses and tags (stability cases build their own geometry).
SyntheticData MakeSyntheticFromPoses(const std::vector<SE3d>& true_poses,
                                     const std::vector<scene::Fiducial>& tags,
                                     const SyntheticOptions& options,
                                     const scene::FloorPlan* floor = nullptr);

struct Errors {
  double position_rms_m = 0;
  double rotation_rms_deg = 0;
  double fiducial_rms_m = 0;
};
// RMS of estimate against truth; with `align` after the rigid motion that best maps the
// estimated fiducial centres onto the true ones (the gauge the priors leave uncertain).
Errors Compare(const std::vector<SE3d>& poses, const std::vector<SE3d>& tags,
               const std::vector<SE3d>& true_poses, const std::vector<SE3d>& true_tags, bool align);

// The non-telecentric camera the calibration tests take as truth (tests/support/camera_specs.hpp).
camera::CameraSpec TrueNonTelecentricCamera();

}  // namespace soi::calib::testing

namespace soi::calib::testing {
// Writes the problem as a capture dataset (metadata with camera_intrinsics and fiducials, one
// record per frame with its detections and a placeholder frame), so the dataset path and the
// CLI can be tested. Tags with `drop_orientation` get no quaternion in the metadata.
Status WriteSyntheticDataset(const std::filesystem::path& dir, const CalibrationProblem& problem,
                             bool drop_orientation = false);
}  // namespace soi::calib::testing
