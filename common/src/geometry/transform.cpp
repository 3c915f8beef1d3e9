#include "soi/common/geometry/transform.hpp"

#include <algorithm>
#include <cmath>

namespace soi::geom {

Mat3d RotationFromYawPitchRoll(double yaw, double pitch, double roll) {
  return (Eigen::AngleAxisd(yaw, Vec3d::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3d::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d YawPitchRollFromRotation(const Mat3d& R) {
  // R = Rz(y) Ry(p) Rx(r): R(2,0) = -sin p. Clamp so rounding never leaves asin's domain.
  const double sp = std::clamp(-R(2, 0), -1.0, 1.0);
  const double pitch = std::asin(sp);
  double yaw = 0.0;
  double roll = 0.0;
  if (std::abs(sp) > 1.0 - 1e-12) {
    // Gimbal lock: only yaw - roll (or yaw + roll) is defined; put it all in yaw.
    roll = 0.0;
    yaw = std::atan2(-R(0, 1), R(1, 1));
  } else {
    yaw = std::atan2(R(1, 0), R(0, 0));
    roll = std::atan2(R(2, 1), R(2, 2));
  }
  return {yaw, pitch, roll};
}

SE3d Interpolate(const SE3d& a, const SE3d& b, double u) {
  return SE3d(a.rotation().slerp(u, b.rotation()),
              (1.0 - u) * a.translation() + u * b.translation());
}

SE2d Interpolate(const SE2d& a, const SE2d& b, double u) {
  const double dtheta = SE2d::WrapAngle(b.theta - a.theta);
  return {(1.0 - u) * a.x + u * b.x, (1.0 - u) * a.y + u * b.y,
          SE2d::WrapAngle(a.theta + u * dtheta)};
}

}  // namespace soi::geom
