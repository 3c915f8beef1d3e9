// Cart physics: a differential-drive cart moved by the wheel speeds the drive actually applies
// (after its ramps), with optional wheel slip and encoder noise, colliding with walls and
// obstacles (the cart stops and a bumper fires). It owns the cart's true pose, which every
// accuracy figure is measured against.
//
// The collision footprint is a disc; obstacles are 2-D segments (walls, and the edges of object
// footprints). Not thread-safe: the simulator's world loop owns it.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "soi/common/geometry/transform.hpp"

namespace soi::sim {

struct Segment2 {
  geom::Vec2d a, b;
};

struct CartGeometry {
  double wheel_diameter_m = 0.165;
  double track_width_m = 0.40;
  double footprint_radius_m = 0.30;  // collision disc around the cart's reference point
  // Camera centre of projection in the cart frame (x forward, y left, z up from the floor),
  // and its rotation relative to the cart (identity: mirror axis vertical).
  geom::Vec3d camera_offset_m{0.0, 0.0, 1.6};
  geom::SE3d::Quat camera_rotation = geom::SE3d::Quat::Identity();
};

struct SlipModel {
  // Fraction of wheel rotation that does not move the cart (0 = perfect traction), drawn per
  // step from N(mean, stddev) and clamped to [0, 1].
  double mean = 0.0;
  double stddev = 0.0;
  // Encoder noise, in radians of wheel rotation per step (white, N(0, stddev)).
  double encoder_noise_rad = 0.0;
};

// What one step did.
struct StepResult {
  // Wheel rotation in radians during the step as the encoders see it (commanded rotation, less
  // nothing for slip, zero while blocked), plus noise.
  double left_wheel_rad = 0;
  double right_wheel_rad = 0;
  bool collided = false;
  bool bumper_front = false;  // the collision was in the direction of travel, forward
  bool bumper_rear = false;
};

class CartPhysics {
 public:
  CartPhysics(CartGeometry geometry, std::vector<Segment2> obstacles, geom::SE2d start,
              uint64_t seed = 1);

  // Advances `dt_s` with wheel angular speeds (rad/s, positive rolls the cart forward).
  // Integrates the exact arc for constant speeds over the step. On contact the cart stays at
  // its last free pose, the wheels are blocked, and the bumper on that side fires.
  StepResult Step(double dt_s, double left_rad_s, double right_rad_s);

  void SetSlip(const SlipModel& slip) { slip_ = slip; }
  // A burst of slip for the next `duration_s` of simulated time (fault injection).
  void SlipBurst(double fraction, double duration_s);

  const geom::SE2d& pose() const { return pose_; }
  void set_pose(const geom::SE2d& p) { pose_ = p; }
  // T_world_camera: the cart pose lifted to 3-D and composed with the camera mounting.
  geom::SE3d camera_pose() const;
  const CartGeometry& geometry() const { return geometry_; }
  // Shortest distance from the footprint disc's edge to an obstacle (negative: overlapping).
  double Clearance(const geom::SE2d& p) const;

 private:
  CartGeometry geometry_;
  std::vector<Segment2> obstacles_;
  geom::SE2d pose_;
  SlipModel slip_;
  double burst_fraction_ = 0, burst_left_s_ = 0;
  std::mt19937_64 rng_;
};

// T_world_camera of a cart standing at `cart_pose`.
geom::SE3d CameraPoseOf(const CartGeometry& geometry, const geom::SE2d& cart_pose);

// Exact pose after moving for `dt` at forward speed v (m/s) and yaw rate w (rad/s).
geom::SE2d IntegrateArc(const geom::SE2d& p, double v, double w, double dt);

}  // namespace soi::sim
