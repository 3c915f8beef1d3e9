// Ceres cost functors of the calibration suite. Poses and tag poses are 6-vectors: an
// angle-axis rotation (3) then a translation (3), of T_world_camera or T_world_tag.
// Functors are immutable after construction; thread-safe.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <string>
#include <type_traits>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/mei.hpp"
#include "soi/common/camera/paraboloid_nontelecentric.hpp"
#include "soi/common/camera/pinhole_radtan.hpp"
#include "soi/common/camera/scalar.hpp"
#include "soi/host/calibration/problem.hpp"

namespace soi::calib::internal {

// p_cam = R_wc^T (X_w - t_wc).
template <typename T>
void WorldToCamera(const T* pose, const T* x_world, T* p_cam) {
  const T d[3] = {x_world[0] - pose[3], x_world[1] - pose[4], x_world[2] - pose[5]};
  const T w_inv[3] = {-pose[0], -pose[1], -pose[2]};
  ceres::AngleAxisRotatePoint(w_inv, d, p_cam);
}

// A point given in a tag's frame, in the world frame: x_w = R_wt c + t_wt.
template <typename T>
void TagToWorld(const T* tag, const Vec3d& c, T* xw) {
  const T ct[3] = {T(c.x()), T(c.y()), T(c.z())};
  ceres::AngleAxisRotatePoint(tag, ct, xw);
  xw[0] += tag[3];
  xw[1] += tag[4];
  xw[2] += tag[5];
}

// Fixed intrinsics: projection with the derivative with respect to the point only (three dual
// slots instead of CameraModel::ProjectJacobian's 3 + parameters; bundle adjustment never
// needs the parameter derivatives). Immutable; thread-safe.
class PointProjector {
 public:
  explicit PointProjector(const camera::CameraModel& cam) : cam_(&cam) {
    const std::string name = cam.ModelName();
    if (name == camera::ParaboloidNonTelecentricModel::kName) {
      kind_ = Kind::kNonTelecentric;
    } else if (name == camera::MeiModel::kName) {
      kind_ = Kind::kMei;
    } else if (name == camera::PinholeRadTanModel::kName) {
      kind_ = Kind::kPinhole;
    }
    for (double v : cam.Parameters()) k_.emplace_back(v);
  }

  // j: d pixel / d point, 2 x 3 row-major.
  bool Project(const double* p, double* pixel, double* j) const {
    switch (kind_) {
      case Kind::kNonTelecentric:
        return ProjectDual<camera::ParaboloidNonTelecentricModel>(p, pixel, j);
      case Kind::kMei: return ProjectDual<camera::MeiModel>(p, pixel, j);
      case Kind::kPinhole: return ProjectDual<camera::PinholeRadTanModel>(p, pixel, j);
      case Kind::kOther: break;
    }
    Eigen::Vector2d u;
    camera::RowJacobian23 jj;
    if (!cam_->ProjectJacobian(Eigen::Vector3d(p[0], p[1], p[2]), &u, &jj, nullptr)) return false;
    pixel[0] = u.x();
    pixel[1] = u.y();
    for (int i = 0; i < 6; ++i) j[i] = jj(i / 3, i % 3);
    return true;
  }

 private:
  using D = camera::Dual<double, 3>;
  enum class Kind { kNonTelecentric, kMei, kPinhole, kOther };
  template <class Model>
  bool ProjectDual(const double* p, double* pixel, double* j) const {
    const D pd[3] = {D::Variable(p[0], 0), D::Variable(p[1], 1), D::Variable(p[2], 2)};
    D px[2];
    if (!Model::Project(k_.data(), pd, px)) return false;
    if (!std::isfinite(px[0].a) || !std::isfinite(px[1].a)) return false;
    for (int r = 0; r < 2; ++r) {
      pixel[r] = px[r].a;
      for (int c = 0; c < 3; ++c) j[r * 3 + c] = px[r].v[static_cast<size_t>(c)];
    }
    return true;
  }
  const camera::CameraModel* cam_;
  Kind kind_ = Kind::kOther;
  std::vector<D> k_;
};

// Projects with fixed intrinsics; for Jets the derivative is chained through the model's exact
// point Jacobian, so only the pose algebra is differentiated by Jets.
template <typename T>
bool ProjectThrough(const PointProjector& cam, const T* p, T* pixel) {
  double u[2], j[6];
  if constexpr (std::is_same_v<T, double>) {
    return cam.Project(p, pixel, j);
  } else {
    const double pd[3] = {p[0].a, p[1].a, p[2].a};
    if (!cam.Project(pd, u, j)) return false;
    for (std::size_t r = 0; r < 2; ++r) {
      pixel[r].a = u[r];
      pixel[r].v = j[3 * r] * p[0].v + j[3 * r + 1] * p[1].v + j[3 * r + 2] * p[2].v;
    }
    return true;
  }
}

// The normalised reprojection residual of world point `xw` seen from `pose` through `Model`
// with parameters `k`; false outside the model's field.
template <class Model, typename T>
bool IntrinsicResidual(const T* k, const T* pose, const T* xw, const Vec2d& obs, double inv_sigma,
                       T* r) {
  T pc[3];
  WorldToCamera(pose, xw, pc);
  T px[2];
  if (!Model::Project(k, pc, px)) return false;
  r[0] = (px[0] - obs.x()) * inv_sigma;
  r[1] = (px[1] - obs.y()) * inv_sigma;
  return true;
}

// Intrinsic calibration: a corner at a fixed world point seen from a free pose, through the
// templated model `Model` with its parameter vector free.
template <class Model>
struct IntrinsicReprojection {
  IntrinsicReprojection(const Vec3d& x_world, const Vec2d& observed, double sigma)
      : x(x_world), obs(observed), inv_sigma(1.0 / sigma) {}
  template <typename T>
  bool operator()(const T* k, const T* pose, T* r) const {
    const T xw[3] = {T(x.x()), T(x.y()), T(x.z())};
    return IntrinsicResidual<Model>(k, pose, xw, obs, inv_sigma, r);
  }
  Vec3d x;
  Vec2d obs;
  double inv_sigma;
};

// Self-calibration: as IntrinsicReprojection, with the tag's pose free as well (held to the
// survey by FiducialPoseFactor), so a mis-recorded tag does not bend the intrinsics.
template <class Model>
struct IntrinsicTagReprojection {
  IntrinsicTagReprojection(const Vec3d& corner_in_tag, const Vec2d& observed, double sigma)
      : c(corner_in_tag), obs(observed), inv_sigma(1.0 / sigma) {}
  template <typename T>
  bool operator()(const T* k, const T* pose, const T* tag, T* r) const {
    T xw[3];
    TagToWorld(tag, c, xw);
    return IntrinsicResidual<Model>(k, pose, xw, obs, inv_sigma, r);
  }
  Vec3d c;
  Vec2d obs;
  double inv_sigma;
};

// Bundle adjustment: corner `corner` of a tag with a free pose, seen from a free camera pose,
// through fixed intrinsics.
struct BundleReprojection {
  BundleReprojection(const PointProjector* camera, const Vec3d& corner_in_tag,
                     const Vec2d& observed, double sigma)
      : cam(camera), c(corner_in_tag), obs(observed), inv_sigma(1.0 / sigma) {}
  template <typename T>
  bool operator()(const T* pose, const T* tag, T* r) const {
    T xw[3];
    TagToWorld(tag, c, xw);
    T pc[3];
    WorldToCamera(pose, xw, pc);
    T px[2];
    if (!ProjectThrough(*cam, pc, px)) return false;
    r[0] = (px[0] - obs.x()) * inv_sigma;
    r[1] = (px[1] - obs.y()) * inv_sigma;
    return true;
  }
  const PointProjector* cam;
  Vec3d c;
  Vec2d obs;
  double inv_sigma;
};

// Planar motion: the camera stays at one (free) height with its mirror axis vertical.
struct PlanarMotionPrior {
  PlanarMotionPrior(double sigma_height, double sigma_tilt)
      : inv_h(1.0 / sigma_height), inv_tilt(1.0 / sigma_tilt) {}
  template <typename T>
  bool operator()(const T* pose, const T* height, T* r) const {
    const T ez[3] = {T(0), T(0), T(1)};
    T axis[3];
    ceres::AngleAxisRotatePoint(pose, ez, axis);
    r[0] = (pose[5] - height[0]) * inv_h;
    r[1] = axis[0] * inv_tilt;
    r[2] = axis[1] * inv_tilt;
    return true;
  }
  double inv_h, inv_tilt;
};

// Wheel odometry between consecutive frames: the planar motion of frame j in frame i.
struct OdometryFactor {
  OdometryFactor(const SE2d& delta, double sigma_xy, double sigma_theta)
      : d(delta), inv_xy(1.0 / sigma_xy), inv_th(1.0 / sigma_theta) {}
  template <typename T>
  bool operator()(const T* pi, const T* pj, T* r) const {
    using std::atan2;
    const T dt[3] = {pj[3] - pi[3], pj[4] - pi[4], pj[5] - pi[5]};
    const T wi_inv[3] = {-pi[0], -pi[1], -pi[2]};
    T local[3];
    ceres::AngleAxisRotatePoint(wi_inv, dt, local);
    const T ex[3] = {T(1), T(0), T(0)};
    T xi[3], xj[3];
    ceres::AngleAxisRotatePoint(pi, ex, xi);
    ceres::AngleAxisRotatePoint(pj, ex, xj);
    const T dtheta = atan2(xj[1], xj[0]) - atan2(xi[1], xi[0]);
    r[0] = (local[0] - d.x) * inv_xy;
    r[1] = (local[1] - d.y) * inv_xy;
    r[2] = geom::WrapAngle(dtheta - T(d.theta)) * inv_th;
    return true;
  }
  SE2d d;
  double inv_xy, inv_th;
};

// The operator's tape-measured tag pose: position and rotation (rotation-vector error in the
// tag frame).
struct FiducialPoseFactor {
  FiducialPoseFactor(const SE3d& prior, double sigma_position, double sigma_rotation)
      : inv_p(1.0 / sigma_position), inv_r(1.0 / sigma_rotation) {
    t = prior.translation();
    const Eigen::AngleAxisd aa(prior.rotation().conjugate());
    w_inv = aa.angle() * aa.axis();
  }
  template <typename T>
  bool operator()(const T* tag, T* r) const {
    T q_tag[4], q_inv[4], q_err[4];
    ceres::AngleAxisToQuaternion(tag, q_tag);
    const T wi[3] = {T(w_inv.x()), T(w_inv.y()), T(w_inv.z())};
    ceres::AngleAxisToQuaternion(wi, q_inv);
    ceres::QuaternionProduct(q_inv, q_tag, q_err);
    T e[3];
    ceres::QuaternionToAngleAxis(q_err, e);
    for (int i = 0; i < 3; ++i) {
      r[i] = (tag[3 + i] - t[i]) * inv_p;
      r[3 + i] = e[i] * inv_r;
    }
    return true;
  }
  Vec3d t, w_inv;
  double inv_p, inv_r;
};

// Pose <-> 6-vector.
inline void PoseToParams(const SE3d& T, double* p) {
  const Eigen::AngleAxisd aa(T.rotation());
  const Vec3d w = aa.angle() * aa.axis();
  for (int i = 0; i < 3; ++i) {
    p[i] = w[i];
    p[3 + i] = T.translation()[i];
  }
}
inline SE3d ParamsToPose(const double* p) {
  return SE3d::FromAngleAxis(Vec3d(p[0], p[1], p[2]), Vec3d(p[3], p[4], p[5]));
}

}  // namespace soi::calib::internal
