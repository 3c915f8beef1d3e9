#include "soi/hw_sim/cart_physics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace soi::sim {

namespace {

double PointSegmentDistance(const geom::Vec2d& p, const Segment2& s) {
  const geom::Vec2d d = s.b - s.a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - s.a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (s.a + t * d - p).norm();
}

}  // namespace

geom::SE2d IntegrateArc(const geom::SE2d& p, double v, double w, double dt) {
  const double dtheta = w * dt;
  double dx = 0.0;
  double dy = 0.0;
  if (std::abs(dtheta) < 1e-9) {
    // Straight-line limit (second-order term keeps it exact to rounding for tiny turns).
    const double mid = p.theta + 0.5 * dtheta;
    dx = v * dt * std::cos(mid);
    dy = v * dt * std::sin(mid);
  } else {
    const double r = v / w;
    dx = r * (std::sin(p.theta + dtheta) - std::sin(p.theta));
    dy = -r * (std::cos(p.theta + dtheta) - std::cos(p.theta));
  }
  return {p.x + dx, p.y + dy, geom::SE2d::WrapAngle(p.theta + dtheta)};
}

CartPhysics::CartPhysics(CartGeometry geometry, std::vector<Segment2> obstacles, geom::SE2d start,
                         uint64_t seed)
    : geometry_(std::move(geometry)), obstacles_(std::move(obstacles)), pose_(start), rng_(seed) {}

void CartPhysics::SlipBurst(double fraction, double duration_s) {
  burst_fraction_ = std::clamp(fraction, 0.0, 1.0);
  burst_left_s_ = duration_s;
}

double CartPhysics::Clearance(const geom::SE2d& p) const {
  double best = std::numeric_limits<double>::infinity();
  const geom::Vec2d c(p.x, p.y);
  for (const Segment2& s : obstacles_) best = std::min(best, PointSegmentDistance(c, s));
  return best - geometry_.footprint_radius_m;
}

StepResult CartPhysics::Step(double dt_s, double left_rad_s, double right_rad_s) {
  StepResult r;
  if (dt_s <= 0) return r;
  double slip = slip_.mean;
  if (slip_.stddev > 0) slip += std::normal_distribution<double>(0.0, slip_.stddev)(rng_);
  if (burst_left_s_ > 0) {
    slip = std::max(slip, burst_fraction_);
    burst_left_s_ -= dt_s;
  }
  slip = std::clamp(slip, 0.0, 1.0);

  const double radius = 0.5 * geometry_.wheel_diameter_m;
  // Ground speeds of the wheels after slip; the encoders see the full wheel rotation.
  const double vl = (1.0 - slip) * left_rad_s * radius;
  const double vr = (1.0 - slip) * right_rad_s * radius;
  const double v = 0.5 * (vl + vr);
  const double w = (vr - vl) / geometry_.track_width_m;
  const geom::SE2d next = IntegrateArc(pose_, v, w, dt_s);

  // Contact: the move would bring the disc into an obstacle it was not already touching (a
  // move that increases clearance is always allowed, so the cart can back away).
  const double before = Clearance(pose_);
  const double after = Clearance(next);
  if (after < 0 && after < before) {
    r.collided = true;
    // Which bumper: the direction of travel relative to the heading.
    r.bumper_front = v >= 0;
    r.bumper_rear = v < 0;
  } else {
    pose_ = next;
    r.left_wheel_rad = left_rad_s * dt_s;
    r.right_wheel_rad = right_rad_s * dt_s;
  }
  if (slip_.encoder_noise_rad > 0) {
    std::normal_distribution<double> n(0.0, slip_.encoder_noise_rad);
    r.left_wheel_rad += n(rng_);
    r.right_wheel_rad += n(rng_);
  }
  return r;
}

geom::SE3d CartPhysics::camera_pose() const {
  return CameraPoseOf(geometry_, pose_);
}

geom::SE3d CameraPoseOf(const CartGeometry& geometry, const geom::SE2d& cart_pose) {
  const geom::SE3d cart = geom::LiftToSE3(cart_pose, 0.0);
  return cart * geom::SE3d(geometry.camera_rotation, geometry.camera_offset_m);
}

}  // namespace soi::sim
