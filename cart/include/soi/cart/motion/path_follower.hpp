// PathFollower: drives a zigzag plan from the live pose. It turns in place at every row end and
// path corner (the plan's turn model) and follows each straight piece with pure pursuit on the
// piece's line (a short look-ahead point on the line, extended past the end so the steering
// stays calm while the cart slows down). Speeds ramp within the acceleration limits and slow to
// a creep near a piece's end.
//
// Robust to jumps in the pose estimate (a fiducial fix after odometry drift): commands stay
// within the speed, yaw-rate and acceleration limits whatever the pose does; a large heading
// error towards the path stops forward motion and turns in place (with hysteresis, so it
// cannot oscillate between the two); a poor estimate (large position covariance) slows the
// cart and, past a limit, holds it still.
//
// Not thread-safe: one control loop calls Start and Update.
#pragma once

#include <Eigen/Core>
#include <initializer_list>
#include <vector>

#include "soi/cart/motion/run_progress.hpp"
#include "soi/common/coverage/region.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/hal/motor_drive.hpp"

namespace soi::cart::motion {

using geom::Vec2d;
using scene::Polygon2;

struct FollowerOptions {
  double wheel_diameter_m = 0.165;
  double track_width_m = 0.40;
  double speed = 0;            // m/s on rows; 0: the plan's speed
  double transit_speed = 0;    // m/s on transitions; 0: the plan's
  double max_accel = 0.25;     // m/s^2
  double max_yaw_rate = 0.6;   // rad/s
  double max_yaw_accel = 1.5;  // rad/s^2
  double lookahead_m = 0.10;
  double creep_speed = 0.02;            // m/s: the slowest approach to a piece's end
  double position_tolerance_m = 0.005;  // a piece ends when the cart is this close to its end
  double heading_tolerance_rad = 0.03;  // turning in place ends within this
  double reacquire_angle_rad = 0.8;     // past this heading error to the path: turn in place
  double max_wheel_rad_s = 10.0;        // the drive's clamp (MotorDriveConfig)
  double resume_overlap_m = 0.05;       // resume this far before the stop point on a row
  // Position standard deviation (sqrt of the trace of the x-y covariance) from which the cart
  // slows, and at which it holds still until the estimate recovers.
  double slow_sigma_m = 0.05;
  double stop_sigma_m = 0.30;

  Status Validate() const;
};

// Never aggregate-initialised: in `{pose, {}}` the `{}` default-constructs the covariance, and
// Eigen's default constructor leaves it uninitialised (a test once held its cart still at -O1
// only, on whatever the stack held). A pose alone has zero covariance; `{pose, {}}` does not
// compile (the deleted constructor wins for an empty braced list).
struct PoseEstimate {
  PoseEstimate() = default;
  PoseEstimate(const geom::SE2d& p) : pose(p) {}  // NOLINT(google-explicit-constructor)
  PoseEstimate(const geom::SE2d& p, const Eigen::Matrix3d& cov) : pose(p), covariance(cov) {}
  PoseEstimate(const geom::SE2d& p, std::initializer_list<double> cov) = delete;

  geom::SE2d pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // x, y, theta
};

enum class FollowPhase { kIdle, kTurning, kDriving, kHolding, kDone };
const char* FollowPhaseName(FollowPhase phase);

struct FollowerCommand {
  hal::WheelSpeeds wheels;  // rad/s per wheel, for MotorDrive::Write
  double v = 0, w = 0;      // the body command, m/s and rad/s
  FollowPhase phase = FollowPhase::kIdle;
  int row = -1;              // row being driven, -1 on a transition
  int next_row = -1;         // the row the cart is heading for (== row while on it)
  double along_m = 0;        // distance along `row` from its start
  double cross_track_m = 0;  // signed (left of the piece positive)
  int completed_row = -1;    // a row finished during this update, else -1
  bool done = false;
};

class PathFollower {
 public:
  // Keeps a copy of the plan's pieces and its region (for approach paths).
  PathFollower(const coverage::ZigzagPlan& plan, FollowerOptions options);

  // Begins (or resumes) the run from `pose`: the approach goes through the region to the
  // first uncovered row of `progress` (all rows when null), at the stop point less the resume
  // overlap. kInvalidArgument for bad options or a progress of another plan.
  Status Start(const PoseEstimate& pose, const RunProgress* progress = nullptr);
  // One control step of `dt_s` seconds with the latest pose estimate.
  FollowerCommand Update(const PoseEstimate& pose, double dt_s);

  bool done() const { return phase_ == FollowPhase::kDone; }

 private:
  struct Piece {
    Vec2d a, b;
    int row = -1;         // the plan row this piece drives, -1 for transit
    int toward_row = -1;  // the row reached at the end of this piece's run
    double along0 = 0;    // along the row where the piece starts
  };
  FollowerCommand Finish(FollowerCommand cmd, double v, double w, double dt_s);

  coverage::ZigzagPlan plan_;
  FollowerOptions options_;
  coverage::WalkableRegion region_;
  std::vector<Piece> pieces_;
  std::size_t piece_ = 0;
  FollowPhase phase_ = FollowPhase::kIdle;
  FollowPhase resume_phase_ = FollowPhase::kTurning;  // what to do when holding ends
  double v_ = 0, w_ = 0;                              // last command, for the acceleration limits
};

}  // namespace soi::cart::motion
