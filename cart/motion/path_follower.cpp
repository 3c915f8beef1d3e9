#include "soi/cart/motion/path_follower.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "soi/cart/motion/plan_io.hpp"

namespace soi::cart::motion {
namespace {

double Cross(const Vec2d& a, const Vec2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

}  // namespace

const char* FollowPhaseName(FollowPhase phase) {
  switch (phase) {
    case FollowPhase::kIdle: return "idle";
    case FollowPhase::kTurning: return "turning";
    case FollowPhase::kDriving: return "driving";
    case FollowPhase::kHolding: return "holding";
    case FollowPhase::kDone: return "done";
  }
  return "?";
}

Status FollowerOptions::Validate() const {
  auto bad = [](const char* field, double v, const char* want) {
    return InvalidArgument(fmt::format("follower options: {} = {} but must be {}", field, v, want));
  };
  if (!(wheel_diameter_m > 0.01 && wheel_diameter_m < 2)) {
    return bad("wheel_diameter_m", wheel_diameter_m, "in (0.01, 2) metres");
  }
  if (!(track_width_m > 0.05 && track_width_m < 5))
    return bad("track_width_m", track_width_m, "in (0.05, 5) metres");
  if (!(speed >= 0 && speed <= 3)) return bad("speed", speed, "in [0, 3] m/s (0: the plan's)");
  if (!(transit_speed >= 0 && transit_speed <= 3)) {
    return bad("transit_speed", transit_speed, "in [0, 3] m/s (0: the plan's)");
  }
  if (!(max_accel > 0 && max_accel <= 10)) return bad("max_accel", max_accel, "in (0, 10] m/s^2");
  if (!(max_yaw_rate > 0 && max_yaw_rate <= 10))
    return bad("max_yaw_rate", max_yaw_rate, "in (0, 10] rad/s");
  if (!(max_yaw_accel > 0 && max_yaw_accel <= 50)) {
    return bad("max_yaw_accel", max_yaw_accel, "in (0, 50] rad/s^2");
  }
  if (!(lookahead_m > 0.005 && lookahead_m <= 2))
    return bad("lookahead_m", lookahead_m, "in (0.005, 2] metres");
  if (!(creep_speed > 0 && creep_speed <= 0.5))
    return bad("creep_speed", creep_speed, "in (0, 0.5] m/s");
  if (!(position_tolerance_m > 0 && position_tolerance_m <= 0.2)) {
    return bad("position_tolerance_m", position_tolerance_m, "in (0, 0.2] metres");
  }
  if (!(heading_tolerance_rad > 0 && heading_tolerance_rad <= 0.5)) {
    return bad("heading_tolerance_rad", heading_tolerance_rad, "in (0, 0.5] rad");
  }
  if (!(reacquire_angle_rad > heading_tolerance_rad && reacquire_angle_rad <= 1.5)) {
    return bad("reacquire_angle_rad", reacquire_angle_rad, "in (heading_tolerance_rad, 1.5] rad");
  }
  if (!(max_wheel_rad_s > 0 && max_wheel_rad_s <= 200)) {
    return bad("max_wheel_rad_s", max_wheel_rad_s, "in (0, 200] rad/s");
  }
  if (!(resume_overlap_m >= 0 && resume_overlap_m <= 5)) {
    return bad("resume_overlap_m", resume_overlap_m, "in [0, 5] metres");
  }
  if (!(slow_sigma_m > 0 && stop_sigma_m > slow_sigma_m)) {
    return bad("stop_sigma_m", stop_sigma_m, "greater than slow_sigma_m > 0");
  }
  return Status::Ok();
}

PathFollower::PathFollower(const coverage::ZigzagPlan& plan, FollowerOptions options)
    : plan_(plan), options_(options), region_(plan.region) {
  if (options_.speed <= 0) options_.speed = plan.options.speed;
  if (options_.transit_speed <= 0) options_.transit_speed = plan.options.transit_speed;
}

Status PathFollower::Start(const PoseEstimate& pose, const RunProgress* progress) {
  SOI_RETURN_IF_ERROR(options_.Validate());
  const int nrows = static_cast<int>(plan_.rows.size());
  if (progress && (progress->plan_hash() != PlanHashHex(plan_) || progress->row_count() != nrows)) {
    return InvalidArgument(
        fmt::format("run progress is for plan {} ({} rows), not this plan {} ({} rows)",
                    progress->plan_hash(), progress->row_count(), PlanHashHex(plan_), nrows));
  }
  pieces_.clear();
  piece_ = 0;
  v_ = w_ = 0;
  auto uncovered = [&](int r) { return !progress || !progress->covered(r); };
  int first = 0;
  while (first < nrows && !uncovered(first)) ++first;
  if (first >= nrows) {
    phase_ = FollowPhase::kDone;
    return Status::Ok();
  }
  const coverage::ZigzagRow& row0 = plan_.rows[first];
  const double len0 = (row0.end - row0.start).norm();
  double along0 = 0;
  if (progress && progress->current_row() == first) {
    along0 = std::clamp(progress->along() - options_.resume_overlap_m, 0.0, len0);
  }
  const Vec2d entry =
      len0 > 0 ? Vec2d(row0.start + (row0.end - row0.start) * (along0 / len0)) : row0.start;
  auto add_path = [&](const std::vector<Vec2d>& path, int toward) {
    for (std::size_t k = 0; k + 1 < path.size(); ++k) {
      if ((path[k + 1] - path[k]).norm() > 1e-9)
        pieces_.push_back({path[k], path[k + 1], -1, toward, 0});
    }
  };
  // Approach: onto the region (if the estimate is outside it), then the shortest path.
  const Vec2d p = pose.pose.translation();
  const Vec2d p_in = region_.ClosestInside(p);
  add_path({p, p_in}, first);
  auto approach = region_.ShortestPath(p_in, entry);
  if (!approach.ok())
    return approach.status().WithContext("approach to row " + std::to_string(first));
  add_path(*approach, first);
  int prev = -1;
  for (int r = first; r < nrows; ++r) {
    if (!uncovered(r)) continue;
    if (prev >= 0) {
      if (r == prev + 1 && static_cast<std::size_t>(prev) < plan_.transitions.size()) {
        add_path(plan_.transitions[prev], r);
      } else {
        auto path = region_.ShortestPath(plan_.rows[prev].end, plan_.rows[r].start);
        if (!path.ok())
          return path.status().WithContext(fmt::format("from row {} to row {}", prev, r));
        add_path(*path, r);
      }
    }
    const coverage::ZigzagRow& row = plan_.rows[r];
    pieces_.push_back({r == first ? entry : row.start, row.end, r, r, r == first ? along0 : 0});
    prev = r;
  }
  phase_ = FollowPhase::kTurning;
  resume_phase_ = FollowPhase::kTurning;
  return Status::Ok();
}

FollowerCommand PathFollower::Finish(FollowerCommand cmd, double v, double w, double dt_s) {
  const double dv = options_.max_accel * dt_s, dw = options_.max_yaw_accel * dt_s;
  v_ += std::clamp(v - v_, -dv, dv);
  w_ += std::clamp(w - w_, -dw, dw);
  const double r = 0.5 * options_.wheel_diameter_m, half = 0.5 * options_.track_width_m;
  double left = (v_ - w_ * half) / r, right = (v_ + w_ * half) / r;
  const double peak = std::max(std::abs(left), std::abs(right));
  if (peak > options_.max_wheel_rad_s) {
    const double k = options_.max_wheel_rad_s / peak;
    left *= k;
    right *= k;
    v_ *= k;
    w_ *= k;
  }
  cmd.wheels = {left, right};
  cmd.v = v_;
  cmd.w = w_;
  cmd.phase = phase_;
  cmd.done = phase_ == FollowPhase::kDone;
  return cmd;
}

FollowerCommand PathFollower::Update(const PoseEstimate& est, double dt_s) {
  FollowerCommand cmd;
  if (!(dt_s > 0) || !std::isfinite(dt_s)) dt_s = 0;
  const geom::SE2d& pose = est.pose;
  const bool pose_ok = std::isfinite(pose.x) && std::isfinite(pose.y) &&
                       std::isfinite(pose.theta) && est.covariance.allFinite();
  if (phase_ == FollowPhase::kIdle || phase_ == FollowPhase::kDone || piece_ >= pieces_.size()) {
    if (piece_ >= pieces_.size() && phase_ != FollowPhase::kIdle) phase_ = FollowPhase::kDone;
    return Finish(cmd, 0, 0, dt_s);
  }
  // Localisation quality: slow down, then hold still, as the estimate gets worse.
  const double sigma = pose_ok
                           ? std::sqrt(std::max(0.0, est.covariance(0, 0) + est.covariance(1, 1)))
                           : std::numeric_limits<double>::infinity();
  if (phase_ == FollowPhase::kHolding) {
    if (sigma < 0.8 * options_.stop_sigma_m) phase_ = FollowPhase::kTurning;
  } else if (sigma >= options_.stop_sigma_m) {
    phase_ = FollowPhase::kHolding;
  }
  const double scale = std::clamp(
      1 - 0.8 * (sigma - options_.slow_sigma_m) / (options_.stop_sigma_m - options_.slow_sigma_m),
      0.2, 1.0);

  const Piece* pc = &pieces_[piece_];
  Vec2d p(pose.x, pose.y);
  auto geometry = [&](const Piece& q, double* s, double* len, Vec2d* u) {
    *len = (q.b - q.a).norm();
    *u = *len > 0 ? Vec2d((q.b - q.a) / *len) : Vec2d(std::cos(pose.theta), std::sin(pose.theta));
    *s = (p - q.a).dot(*u);
  };
  double s = 0, len = 0;
  Vec2d u;
  if (pose_ok) geometry(*pc, &s, &len, &u);
  // A piece ends once the cart is within tolerance of (or past) its end along the line.
  if (pose_ok && phase_ != FollowPhase::kHolding &&
      (len <= options_.position_tolerance_m || len - s <= options_.position_tolerance_m)) {
    if (pc->row >= 0) cmd.completed_row = pc->row;
    ++piece_;
    phase_ = FollowPhase::kTurning;
    if (piece_ >= pieces_.size()) {
      phase_ = FollowPhase::kDone;
      cmd.row = pc->row;
      cmd.next_row = -1;
      cmd.along_m = pc->along0 + len;
      return Finish(cmd, 0, 0, dt_s);
    }
    pc = &pieces_[piece_];
    geometry(*pc, &s, &len, &u);
  }
  cmd.row = pc->row;
  cmd.next_row = pc->row >= 0 ? pc->row : pc->toward_row;
  cmd.along_m = pc->along0 + std::clamp(s, 0.0, len);
  cmd.cross_track_m = pose_ok ? Cross(u, p - pc->a) : 0.0;
  if (!pose_ok || phase_ == FollowPhase::kHolding) {
    phase_ = FollowPhase::kHolding;
    return Finish(cmd, 0, 0, dt_s);
  }
  // Pursuit point: on the piece's line, a look-ahead past the projection (beyond the end too).
  const Vec2d target = pc->a + u * (std::max(s, 0.0) + options_.lookahead_m);
  const Vec2d d = target - p;
  const double dist = d.norm();
  const double alpha = geom::WrapAngle(std::atan2(d.y(), d.x()) - pose.theta);
  if (phase_ == FollowPhase::kDriving && std::abs(alpha) > options_.reacquire_angle_rad) {
    phase_ = FollowPhase::kTurning;
  }
  if (phase_ == FollowPhase::kTurning) {
    if (std::abs(alpha) <= options_.heading_tolerance_rad) {
      phase_ = FollowPhase::kDriving;
    } else {
      // Decelerate to stop exactly at the heading: w^2 = 2 a |e|, and a gentle P term near 0.
      const double mag =
          std::min({options_.max_yaw_rate, std::sqrt(2 * options_.max_yaw_accel * std::abs(alpha)),
                    3.0 * std::abs(alpha)});
      return Finish(cmd, 0, std::copysign(mag, alpha), dt_s);
    }
  }
  const double vmax = (pc->row >= 0 ? options_.speed : options_.transit_speed) * scale;
  const double remaining = std::max(0.0, len - s);
  double v =
      std::min(vmax, std::max(options_.creep_speed, std::sqrt(2 * options_.max_accel * remaining)));
  const double kappa = dist > 1e-6 ? 2 * std::sin(alpha) / dist : 0.0;
  double w = v * kappa;
  if (std::abs(w) > options_.max_yaw_rate) {
    v *= options_.max_yaw_rate / std::abs(w);
    w = std::copysign(options_.max_yaw_rate, w);
  }
  return Finish(cmd, v, w, dt_s);
}

}  // namespace soi::cart::motion
