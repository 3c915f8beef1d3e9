// The daemon's live pose: the fiducial tracker and the pose filter (soi::cart_tracking) fed by
// the capture pipeline's frames, with the wheel odometry the control loop reads.
//
// As the capture pipeline's FrameAnalyzer it runs on the analyzer thread: for each frame it
// advances the filter with the wheel rotation up to the frame's stamp (from OdometryHistory),
// tracks the fiducials with the filter's prior, updates the filter with the bearings to their
// corners (or centres, LocalizerOptions::corner_bearings) and
// annotates the frame (detections, T_world_camera, covariance, flags). Before the first fix it
// detects on the whole frame and initialises from the bearings (closed form + refinement).
// As the PoseProvider it gives the writer thread the odometry at a frame's stamp.
// Live() serves the control loop and the API: the pose at the last frame, carried forward to
// now by the wheel rotation since (dead reckoning between frames).
//
// Thread-safety: Analyze on the analyzer thread, At on the writer thread, Live/Reset from any
// thread; the shared state sits behind a mutex.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "soi/cart/capture/analyzer.hpp"
#include "soi/cart/daemon/odometry_history.hpp"
#include "soi/cart/tracking/pose_filter.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::cart::daemon {

enum class LivePoseSource { kNone, kFiducials, kOdometry };

struct LivePose {
  bool valid = false;  // false until the first fix (or an explicit Reset)
  std::int64_t stamp_ns = 0;
  geom::SE2d pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  LivePoseSource source = LivePoseSource::kNone;
  std::vector<std::uint32_t> visible_ids;  // tags found in the last frame
  int predicted = 0;
  double tracking_ms = 0;
  std::uint64_t frames = 0;
  std::uint64_t fixes = 0;  // frames whose bearings gave a fix (one tag's corners, or two tags)
  // While there is no fix: what the last frame's attempt at one saw and why it failed (the tags
  // found, the pose solve's refusal), for the operator and a run that gives up.
  std::string no_fix_reason;
};

struct LocalizerOptions {
  fiducial::TrackerOptions tracker;
  tracking::PoseFilterOptions filter;
  // The filter and the first fix take the tags' corners (one tag is a fix) rather than their
  // centres (a fix needs filter.min_fiducials tags).
  bool corner_bearings = true;
  double wheel_diameter_m = 0.165;
  double track_width_m = 0.40;
};

// Why the first fix does not come, for the operator: the tags found with their size in pixels
// and decision margin, the pose solve's refusal, what the floor plan predicts from where a
// refused fit puts the cart (each tag found, too small for the tracker or not found), and what a
// fix needs.
std::string NoFixDiagnosis(const fiducial::TrackResult& r, const Status& why,
                           const std::optional<fiducial::PlanarPoseEstimate>& rough,
                           const fiducial::VisibilityPredictor& predictor,
                           const geom::SE3d& T_cart_camera);

class Localizer final : public capture::FrameAnalyzer, public capture::PoseProvider {
 public:
  // `scene` gives the walls that hide tags; `map` is the fiducial map the cart was given.
  static Result<std::unique_ptr<Localizer>> Create(const scene::Scene& scene,
                                                   fiducial::FiducialMap map,
                                                   const camera::CameraModel& camera,
                                                   const LocalizerOptions& options,
                                                   const OdometryHistory& odometry);

  Status Analyze(const capture::FrameView& frame, capture::FrameAnnotations* out) override;
  bool At(std::int64_t stamp_ns, capture::PoseSample* out) override;

  LivePose Live() const;
  // Forgets the filter's state and starts from `pose` (an operator's placement).
  Status Reset(const geom::SE2d& pose, const Eigen::Matrix3d& covariance);

 private:
  Localizer(fiducial::FiducialMap map, const LocalizerOptions& options,
            const OdometryHistory& odometry);
  geom::SE2d Odometry(const WheelAngles& w) const;

  fiducial::FiducialMap map_;
  LocalizerOptions options_;
  const OdometryHistory& odometry_;
  std::unique_ptr<fiducial::FiducialTracker> tracker_;
  std::unique_ptr<tracking::PoseFilter> filter_;
  std::unique_ptr<fiducial::PoseFromBearings> initializer_;
  fiducial::TrackResult result_;  // reused frame to frame
  int gated_frames_ = 0;          // consecutive frames whose bearings were all rejected
  int frames_without_fix_ = 0;    // consecutive frames with fewer than two accepted bearings
  std::uint64_t reinitialisations_ = 0;

  mutable std::mutex mu_;  // guards the members below
  bool initialised_ = false;
  bool reset_pending_ = false;
  geom::SE2d reset_pose_;
  Eigen::Matrix3d reset_cov_ = Eigen::Matrix3d::Identity();
  bool have_wheels_ = false;
  WheelAngles last_wheels_;  // the wheel angles the filter has advanced to
  geom::SE2d odom_pose_;     // the filter's dead-reckoned pose at last_wheels_
  LivePose live_;
};

// Advances a planar pose by the rotation of two wheels (radians, forward positive): the exact
// arc of a differential drive.
geom::SE2d RollWheels(const geom::SE2d& pose, double left_rad, double right_rad,
                      double wheel_diameter_m, double track_width_m);

}  // namespace soi::cart::daemon
