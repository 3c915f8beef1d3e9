// Rigid transforms: SE(3) for camera and fiducial poses, SE(2) for the cart on the floor.
//
// Conventions used everywhere in the project:
//  - world frame: x east, y north, z up; the capture plane is z = camera height;
//  - a pose `T_a_b` maps coordinates in frame b to frame a (p_a = T_a_b * p_b); a camera pose
//    is T_world_camera;
//  - camera frame of the catadioptric camera: z along the mirror axis, pointing up (the mirror
//    looks down at the lower hemisphere, so scene rays have z <= 0 in the camera frame).
// Templated on the scalar so ceres::Jet flows through for automatic differentiation.
// Value types; not synchronised.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace soi::geom {

template <typename T>
using Vec2 = Eigen::Matrix<T, 2, 1>;
template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;
using Vec2d = Vec2<double>;
using Vec3d = Vec3<double>;
using Mat3d = Mat3<double>;

template <typename T>
class SE3 {
 public:
  using Quat = Eigen::Quaternion<T>;

  SE3() : q_(Quat::Identity()), t_(Vec3<T>::Zero()) {}
  SE3(const Quat& q, const Vec3<T>& t) : q_(q.normalized()), t_(t) {}
  SE3(const Mat3<T>& R, const Vec3<T>& t) : q_(Quat(R).normalized()), t_(t) {}

  static SE3 Identity() { return SE3(); }
  static SE3 Translation(const Vec3<T>& t) { return SE3(Quat::Identity(), t); }
  // Rotation by the angle-axis vector `w` (|w| = angle in radians), then translation.
  static SE3 FromAngleAxis(const Vec3<T>& w, const Vec3<T>& t) { return SE3(ExpSO3(w), t); }

  const Quat& rotation() const { return q_; }
  const Vec3<T>& translation() const { return t_; }
  Mat3<T> rotationMatrix() const { return q_.toRotationMatrix(); }
  Eigen::Matrix<T, 4, 4> matrix() const {
    Eigen::Matrix<T, 4, 4> m = Eigen::Matrix<T, 4, 4>::Identity();
    m.template topLeftCorner<3, 3>() = rotationMatrix();
    m.template topRightCorner<3, 1>() = t_;
    return m;
  }

  Vec3<T> operator*(const Vec3<T>& p) const { return q_ * p + t_; }
  SE3 operator*(const SE3& o) const { return SE3(q_ * o.q_, q_ * o.t_ + t_); }
  SE3 inverse() const {
    const Quat qi = q_.conjugate();
    return SE3(qi, -(qi * t_));
  }
  // Rotates a direction (no translation).
  Vec3<T> rotate(const Vec3<T>& d) const { return q_ * d; }

  template <typename U>
  SE3<U> cast() const {
    return SE3<U>(q_.template cast<U>(), t_.template cast<U>());
  }

  // SO(3) exponential map, accurate near zero angle (Taylor terms below 1e-8 rad).
  static Quat ExpSO3(const Vec3<T>& w) {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T theta2 = w.squaredNorm();
    if (theta2 < T(1e-16)) {
      // q = (1, w/2) to first order; normalised by the constructor.
      return Quat(T(1), w.x() * T(0.5), w.y() * T(0.5), w.z() * T(0.5));
    }
    const T theta = sqrt(theta2);
    const T k = sin(theta * T(0.5)) / theta;
    return Quat(cos(theta * T(0.5)), w.x() * k, w.y() * k, w.z() * k);
  }
  // SO(3) logarithm: the angle-axis vector of q, angle in [0, pi].
  static Vec3<T> LogSO3(Quat q) {
    using std::atan2;
    using std::sqrt;
    if (q.w() < T(0)) q.coeffs() = -q.coeffs();
    const Vec3<T> v = q.vec();
    const T s2 = v.squaredNorm();
    if (s2 < T(1e-20)) return v * T(2);
    const T s = sqrt(s2);
    return v * (T(2) * atan2(s, q.w()) / s);
  }

 private:
  Quat q_;
  Vec3<T> t_;
};

using SE3d = SE3<double>;

// Planar pose of the cart: position (x, y) on the floor and heading theta (radians, from +x
// toward +y).
// An angle wrapped into (-pi, pi], as atan2(sin a, cos a): exact enough for every caller and
// differentiable, so Ceres' jets flow through it.
template <typename T>
T WrapAngle(const T& a) {
  using std::atan2;
  using std::cos;
  using std::sin;
  return atan2(sin(a), cos(a));
}

template <typename T>
struct SE2 {
  T x{0}, y{0}, theta{0};

  Vec2<T> translation() const { return {x, y}; }
  Vec2<T> operator*(const Vec2<T>& p) const {
    using std::cos;
    using std::sin;
    const T c = cos(theta), s = sin(theta);
    return {c * p.x() - s * p.y() + x, s * p.x() + c * p.y() + y};
  }
  SE2 operator*(const SE2& o) const {
    const Vec2<T> p = (*this) * Vec2<T>(o.x, o.y);
    return {p.x(), p.y(), WrapAngle(theta + o.theta)};
  }
  SE2 inverse() const {
    using std::cos;
    using std::sin;
    const T c = cos(theta), s = sin(theta);
    return {-(c * x + s * y), s * x - c * y, WrapAngle(-theta)};
  }
  // Wraps an angle into (-pi, pi] (geom::WrapAngle).
  static T WrapAngle(T a) { return geom::WrapAngle(a); }
};

using SE2d = SE2<double>;

// The 3-D pose of a frame riding on a planar pose at height z (rotation about world z only).
template <typename T>
SE3<T> LiftToSE3(const SE2<T>& p, T z) {
  return SE3<T>::FromAngleAxis(Vec3<T>(T(0), T(0), p.theta), Vec3<T>(p.x, p.y, z));
}

// The planar pose under an SE(3) pose: its (x, y) and its yaw (heading of the frame's x axis
// projected onto the floor).
template <typename T>
SE2<T> ProjectToSE2(const SE3<T>& p) {
  using std::atan2;
  const Vec3<T> ex = p.rotate(Vec3<T>(T(1), T(0), T(0)));
  return {p.translation().x(), p.translation().y(), atan2(ex.y(), ex.x())};
}

// Yaw (about z), pitch (about y), roll (about x), applied as R = Rz(yaw) Ry(pitch) Rx(roll).
Mat3d RotationFromYawPitchRoll(double yaw, double pitch, double roll);
Eigen::Vector3d YawPitchRollFromRotation(const Mat3d& R);

// Interpolation between two poses at fraction u in [0, 1]: slerp on rotation, linear on
// translation (what a cart moving at constant speed between two index records does).
SE3d Interpolate(const SE3d& a, const SE3d& b, double u);
SE2d Interpolate(const SE2d& a, const SE2d& b, double u);

}  // namespace soi::geom
