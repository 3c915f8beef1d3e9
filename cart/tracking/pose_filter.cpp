#include "soi/cart/tracking/pose_filter.hpp"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "soi/common/fiducial/pose_from_bearings.hpp"

namespace soi::cart::tracking {
namespace {

using Jet3 = ceres::Jet<double, 3>;

// Residual (normalised) and its 2x3 Jacobian at xyt (relative to origin) by forward-mode Jets.
void Linearise(const Eigen::Vector3d& xyt, const geom::Vec3d& fiducial, const geom::SE3d& T_cc,
               const fiducial::Bearing& b, const geom::Vec2d& origin, Eigen::Vector2d* r,
               Eigen::Matrix<double, 2, 3>* H) {
  Jet3 x[3];
  for (int k = 0; k < 3; ++k) x[k] = Jet3(xyt[k], k);
  const Eigen::Matrix<Jet3, 2, 1> rj =
      fiducial::BearingResidual(x, fiducial, T_cc, b.direction, b.sigma_rad, origin);
  for (int i = 0; i < 2; ++i) {
    (*r)[i] = rj[i].a;
    H->row(i) = rj[i].v.transpose();
  }
}

// The gate for `dof` residuals at the confidence `gate_2dof` states for one bearing (2 dof):
// chi-square quantiles at 99.9 % are 13.82, 18.47, 22.46 and 26.12 for 2, 4, 6 and 8 dof;
// other confidences scale with the 2-dof gate (Wilson-Hilferty is not worth it here).
double GateChi2(double gate_2dof, int dof) {
  static constexpr double kQ999[] = {13.82, 18.47, 22.46, 26.12, 29.59, 32.91, 36.12, 39.25};
  const int k = std::clamp(dof / 2, 1, 8);
  return gate_2dof * kQ999[k - 1] / kQ999[0];
}

bool UsableBearing(const fiducial::Bearing& b) {
  return b.direction.allFinite() && b.direction.norm() > 1e-12 && std::isfinite(b.sigma_rad) &&
         b.sigma_rad > 0;
}

}  // namespace

Status PoseFilterOptions::Validate() const {
  auto bad = [](const char* field, const char* range) {
    return InvalidArgument(std::string("pose filter options: ") + field + " must be " + range);
  };
  if (!(odometry.wheel_diameter_m > 0)) return bad("odometry.wheel_diameter_m", "> 0");
  if (!(odometry.track_width_m > 0)) return bad("odometry.track_width_m", "> 0");
  if (!(odometry.sigma_fraction >= 0)) return bad("odometry.sigma_fraction", ">= 0");
  if (!(odometry.sigma_floor_m > 0)) return bad("odometry.sigma_floor_m", "> 0");
  if (!(odometry.slip_sigma_fraction >= 0)) return bad("odometry.slip_sigma_fraction", ">= 0");
  if (!(odometry.travel_scale_sigma >= 0 && odometry.travel_scale_sigma < 0.5)) {
    return bad("odometry.travel_scale_sigma", "in [0, 0.5)");
  }
  if (!(odometry.travel_scale_walk >= 0)) return bad("odometry.travel_scale_walk", ">= 0");
  if (distrust_after < 0) return bad("distrust_after", ">= 0 (0: never)");
  if (!(gate_chi2 > 0)) return bad("gate_chi2", "> 0");
  if (min_fiducials < 1) return bad("min_fiducials", ">= 1");
  if (iterations < 1 || iterations > 20) return bad("iterations", "in 1..20");
  if (!T_cart_camera.translation().allFinite()) return bad("T_cart_camera", "finite");
  return Status::Ok();
}

PoseFilter::PoseFilter(const fiducial::FiducialMap& map, PoseFilterOptions options)
    : map_(&map),
      options_(std::move(options)),
      judged_(map.size(), 0),
      contradicted_(map.size(), 0) {}

Status PoseFilter::Reset(const geom::SE2d& pose, const Eigen::Matrix3d& covariance) {
  SOI_RETURN_IF_ERROR(options_.Validate());
  if (!std::isfinite(pose.x) || !std::isfinite(pose.y) || !std::isfinite(pose.theta)) {
    return InvalidArgument("pose filter: reset pose is not finite");
  }
  if (!covariance.allFinite() ||
      (covariance - covariance.transpose()).norm() > 1e-9 * (1 + covariance.norm())) {
    return InvalidArgument("pose filter: reset covariance is not finite and symmetric");
  }
  if (Eigen::LLT<Eigen::Matrix3d>(covariance).info() != Eigen::Success) {
    return InvalidArgument("pose filter: reset covariance is not positive definite");
  }
  pose_ = {pose.x, pose.y, geom::SE2d::WrapAngle(pose.theta)};
  odom_ = pose_;
  scale_ = 1.0;
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P.topLeftCorner<3, 3>() = covariance;
  const double ss = options_.odometry.travel_scale_sigma;
  P(3, 3) = ss > 0 ? ss * ss : 1.0;  // a placeholder when the scale is fixed: never coupled
  SetCovariance(P);
  return Status::Ok();
}

void PoseFilter::SetCovariance(const Eigen::Matrix4d& P) {
  cov4_ = 0.5 * (P + P.transpose());
  if (!(options_.odometry.travel_scale_sigma > 0)) {
    cov4_.row(3).head<3>().setZero();
    cov4_.col(3).head<3>().setZero();
  }
  cov_ = cov4_.topLeftCorner<3, 3>();
}

Status PoseFilter::PredictWheels(double left_rad, double right_rad) {
  if (!std::isfinite(left_rad) || !std::isfinite(right_rad)) {
    return InvalidArgument("pose filter: wheel rotation is not finite");
  }
  const OdometryModel& m = options_.odometry;
  const bool scaled = m.travel_scale_sigma > 0;
  const double k = scaled ? scale_ : 1.0;
  const double W = m.track_width_m;
  // Encoder travel of each wheel, then the ground step with the travel scale.
  const double el = 0.5 * m.wheel_diameter_m * left_rad;
  const double er = 0.5 * m.wheel_diameter_m * right_rad;
  const double sl = k * el, sr = k * er;
  const double ds = 0.5 * (sl + sr), dth = (sr - sl) / W;
  // Exact arc: chord of length ds * sinc(dth / 2) at the mid heading.
  auto step = [W](geom::SE2d& p, double l, double r) {
    const double d = 0.5 * (l + r), t = (r - l) / W, h = 0.5 * t;
    const double chord = std::abs(h) < 1e-9 ? d : d * std::sin(h) / h;
    p.x += chord * std::cos(p.theta + h);
    p.y += chord * std::sin(p.theta + h);
    p.theta = geom::SE2d::WrapAngle(p.theta + t);
  };
  const double half = 0.5 * dth;
  const double chord = std::abs(half) < 1e-9 ? ds : ds * std::sin(half) / half;
  const double phi = pose_.theta + half;
  const double c = std::cos(phi), s = std::sin(phi);
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 2) = -chord * s;
  F(1, 2) = chord * c;
  // d(step)/d(scale): the whole arc stretches (chord and turn scale together, to first order).
  if (scaled) {
    F(0, 3) = chord * c / k;
    F(1, 3) = chord * s / k;
    F(2, 3) = dth / k;
  }
  Eigen::Matrix<double, 4, 2> G = Eigen::Matrix<double, 4, 2>::Zero();
  G.topRows<3>() << 0.5 * c + ds * s / (2 * W), 0.5 * c - ds * s / (2 * W),  //
      0.5 * s - ds * c / (2 * W), 0.5 * s + ds * c / (2 * W),                //
      -1.0 / W, 1.0 / W;
  const double ql = m.sigma_fraction * std::abs(sl) + m.sigma_floor_m;
  const double qr = m.sigma_fraction * std::abs(sr) + m.sigma_floor_m;
  const Eigen::Vector2d q(ql * ql, qr * qr);
  // Common-mode slip scales the whole step (travel and turn) by (1 - slip): rank-one noise.
  Eigen::Vector4d slip_dir = Eigen::Vector4d::Zero();
  slip_dir.head<3>() = m.slip_sigma_fraction * Eigen::Vector3d(c * ds, s * ds, dth);
  Eigen::Matrix4d Q = G * q.asDiagonal() * G.transpose() + slip_dir * slip_dir.transpose();
  if (scaled) Q(3, 3) = m.travel_scale_walk * m.travel_scale_walk * std::abs(ds);
  SetCovariance(F * cov4_ * F.transpose() + Q);
  step(pose_, sl, sr);
  step(odom_, el, er);
  return Status::Ok();
}

void PoseFilter::Judge(int tag, bool contradicted) {
  const auto i = static_cast<std::size_t>(tag);
  const bool before = Distrusted(tag);
  ++judged_[i];
  if (contradicted) ++contradicted_[i];
  if (!before && Distrusted(tag)) distrusted_tags_.push_back(tag);
}

bool PoseFilter::Distrusted(int tag) const {
  const auto i = static_cast<std::size_t>(tag);
  if (options_.distrust_after <= 0) return false;
  return contradicted_[i] >= static_cast<std::uint32_t>(options_.distrust_after) &&
         2 * contradicted_[i] >= judged_[i];
}

FilterUpdateStats PoseFilter::Update(std::span<const fiducial::Bearing> bearings) {
  FilterUpdateStats st;
  const geom::Vec2d origin(pose_.x, pose_.y);
  const Eigen::Vector3d x0(0, 0, pose_.theta);
  const geom::SE3d& T_cc = options_.T_cart_camera;
  // Gate at the prediction, a tag at a time: the bearings to one tag's points (they come
  // together) are accepted or refused jointly, so a mis-surveyed tag, whose corners are each a
  // little off the same way, is refused as a whole rather than letting its least-wrong corners
  // through. Kept by index, no allocation for typical frames: fixed-capacity lists.
  constexpr int kMaxBearings = 256;
  constexpr int kMaxGroup = 8;
  int accepted[kMaxBearings];
  int n = 0;
  int gated_tags[kMaxBearings];  // tags refused at the prediction
  int n_gated_tags = 0;
  for (std::size_t i = 0; i < bearings.size();) {
    const int tag = bearings[i].map_index;
    int group[kMaxGroup];
    int m = 0;
    std::size_t j = i;
    for (; j < bearings.size() && bearings[j].map_index == tag; ++j) {
      const fiducial::Bearing& b = bearings[j];
      if (tag < 0 || static_cast<std::size_t>(tag) >= map_->size()) {
        ++st.unknown;
      } else if (Distrusted(tag)) {
        ++st.gated;
        ++st.distrusted;
      } else if (!UsableBearing(b) || b.corner < -1 || b.corner >= fiducial::kCornersPerTag) {
        ++st.non_finite;
      } else if (m < kMaxGroup) {
        group[m++] = static_cast<int>(j);
      } else {
        ++st.gated;
      }
    }
    i = j;
    if (m == 0) continue;
    Eigen::Matrix<double, 2 * kMaxGroup, 1> r = Eigen::Matrix<double, 2 * kMaxGroup, 1>::Zero();
    Eigen::Matrix<double, 2 * kMaxGroup, 3> H = Eigen::Matrix<double, 2 * kMaxGroup, 3>::Zero();
    for (int k = 0; k < m; ++k) {
      const fiducial::Bearing& b = bearings[static_cast<std::size_t>(group[k])];
      Eigen::Vector2d rk;
      Eigen::Matrix<double, 2, 3> Hk;
      Linearise(x0, (*map_)[static_cast<std::size_t>(tag)].Point(b.corner), T_cc, b, origin, &rk,
                &Hk);
      r.segment<2>(2 * k) = rk;
      H.block<2, 3>(2 * k, 0) = Hk;
    }
    // Fixed-capacity matrices: no allocation per tag per frame.
    using Innovation =
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 2 * kMaxGroup, 2 * kMaxGroup>;
    const int dof = 2 * m;
    Innovation S = H.topRows(dof) * cov_ * H.topRows(dof).transpose();
    S.diagonal().array() += 1.0;
    const double d2 = r.head(dof).dot(S.ldlt().solve(r.head(dof)));
    if (!(d2 <= GateChi2(options_.gate_chi2, dof)) || n + m > kMaxBearings) {
      st.gated += m;
      if (n_gated_tags < kMaxBearings) gated_tags[n_gated_tags++] = tag;
      continue;
    }
    for (int k = 0; k < m; ++k) accepted[n++] = group[k];
  }
  if (n > 0) {
    // Iterated update in information form over (x, y, theta, scale); bearings see the pose
    // only, the scale moves through its correlation with the pose.
    const Eigen::Matrix4d A0 = cov4_.inverse();
    const Eigen::Vector4d s0(x0[0], x0[1], x0[2], scale_);
    Eigen::Vector4d x = s0;
    Eigen::Matrix4d A = A0;
    const auto solve = [&] {
      x = s0;
      A = A0;
      for (int it = 0; it < options_.iterations; ++it) {
        A = A0;
        Eigen::Vector4d dx = x - s0;
        dx[2] = geom::SE2d::WrapAngle(dx[2]);
        Eigen::Vector4d g = A0 * dx;
        for (int k = 0; k < n; ++k) {
          const fiducial::Bearing& b = bearings[static_cast<std::size_t>(accepted[k])];
          Eigen::Vector2d r;
          Eigen::Matrix<double, 2, 3> H;
          Linearise(x.head<3>(), (*map_)[static_cast<std::size_t>(b.map_index)].Point(b.corner),
                    T_cc, b, origin, &r, &H);
          A.topLeftCorner<3, 3>() += H.transpose() * H;
          g.head<3>() += H.transpose() * r;
        }
        const Eigen::Vector4d step = -A.ldlt().solve(g);
        if (!step.allFinite()) break;
        x += step;
        if (step.head<2>().norm() < 1e-7 && std::abs(step[2]) < 1e-8) break;
      }
    };
    solve();
    // A tag the others contradict (a survey's blunder: its corners agree with each other, not
    // with the rest) passes a gate at a vague prediction; after the fit its residuals stand out.
    // The worst such tag goes and the fit is redone, while two tags remain to fix the pose.
    for (int round = 0; round < 2; ++round) {
      int worst_tag = -1, tags = 0;
      double worst = 0;
      int judged[kMaxBearings];  // the tags of this round's fit
      for (int k = 0; k < n;) {
        const int tag = bearings[static_cast<std::size_t>(accepted[k])].map_index;
        judged[tags] = tag;
        double d2 = 0;
        int m = 0;
        for (; k < n && bearings[static_cast<std::size_t>(accepted[k])].map_index == tag;
             ++k, ++m) {
          const fiducial::Bearing& b = bearings[static_cast<std::size_t>(accepted[k])];
          Eigen::Vector2d r;
          Eigen::Matrix<double, 2, 3> H;
          Linearise(x.head<3>(), (*map_)[static_cast<std::size_t>(tag)].Point(b.corner), T_cc, b,
                    origin, &r, &H);
          d2 += r.squaredNorm();
        }
        ++tags;
        const double excess = d2 / GateChi2(options_.gate_chi2, 2 * m);
        if (excess > 1 && excess > worst) {
          worst = excess;
          worst_tag = tag;
        }
      }
      // Three tags or more can tell which one is wrong: each is judged once a frame, and so
      // is a tag the gate refused while two or more others made the fit.
      if (round == 0 && tags >= 3)
        for (int t = 0; t < tags; ++t) Judge(judged[t], judged[t] == worst_tag);
      if (round == 0 && tags >= 2)
        for (int t = 0; t < n_gated_tags; ++t) Judge(gated_tags[t], true);
      if (worst_tag < 0 || tags < 3) break;
      int kept = 0;
      for (int k = 0; k < n; ++k) {
        if (bearings[static_cast<std::size_t>(accepted[k])].map_index == worst_tag) {
          ++st.gated;
          ++st.contradicted;
        } else {
          accepted[kept++] = accepted[k];
        }
      }
      n = kept;
      solve();
    }
    const Eigen::Matrix4d P = A.inverse();
    if (x.allFinite() && P.allFinite()) {
      pose_ = {origin.x() + x[0], origin.y() + x[1], geom::SE2d::WrapAngle(x[2])};
      if (options_.odometry.travel_scale_sigma > 0) scale_ = x[3];
      SetCovariance(P);
    }
  }
  st.accepted = n;
  // Distinct tags among the accepted bearings (they come grouped by tag, a tag's corners
  // together; a repeat further down is counted once too).
  for (int k = 0; k < n; ++k) {
    const int tag = bearings[static_cast<std::size_t>(accepted[k])].map_index;
    bool seen = false;
    for (int j = 0; j < k && !seen; ++j)
      seen = bearings[static_cast<std::size_t>(accepted[j])].map_index == tag;
    st.tags += seen ? 0 : 1;
  }
  if (st.tags < options_.min_fiducials) st.flags |= dataset::kFlagFewFiducials;
  if (st.accepted == 0) st.flags |= dataset::kFlagOdometryOnly;
  return st;
}

geom::SE3d PoseFilter::CameraPose() const {
  return geom::LiftToSE3(pose_, 0.0) * options_.T_cart_camera;
}

Eigen::Matrix<double, 6, 6> PoseFilter::CameraCovariance() const {
  const geom::Vec3d o = options_.T_cart_camera.translation();
  const geom::Mat3d R_cc = options_.T_cart_camera.rotationMatrix();
  const double c = std::cos(pose_.theta), s = std::sin(pose_.theta);
  Eigen::Matrix<double, 6, 3> J = Eigen::Matrix<double, 6, 3>::Zero();
  J(0, 0) = 1;
  J(1, 1) = 1;
  J(0, 2) = -s * o.x() - c * o.y();
  J(1, 2) = c * o.x() - s * o.y();
  J.block<3, 1>(3, 2) = R_cc.transpose() * geom::Vec3d::UnitZ();
  Eigen::Matrix<double, 6, 6> C = J * cov_ * J.transpose();
  // What the planar model takes as known: camera height and tilt (floor unevenness).
  C(2, 2) += options_.height_sigma_m * options_.height_sigma_m;
  const geom::Mat3d R_wc = CameraPose().rotationMatrix();
  const geom::Mat3d tilt_world =
      options_.tilt_sigma_rad * options_.tilt_sigma_rad *
      (geom::Mat3d::Identity() - geom::Vec3d::UnitZ() * geom::Vec3d::UnitZ().transpose());
  C.block<3, 3>(3, 3) += R_wc.transpose() * tilt_world * R_wc;
  return C;
}

fiducial::PosePrior PoseFilter::Prior() const {
  fiducial::PosePrior p;
  p.T_world_camera = CameraPose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov_.topLeftCorner<2, 2>());
  p.position_sigma_m = std::sqrt(std::max(0.0, eig.eigenvalues()[1]));
  p.heading_sigma_rad = std::sqrt(std::max(0.0, cov_(2, 2)));
  return p;
}

void PoseFilter::FillRecord(const FilterUpdateStats& stats, dataset::FrameRecord* record) const {
  const geom::SE3d T = CameraPose();
  for (int i = 0; i < 3; ++i) record->position[static_cast<std::size_t>(i)] = T.translation()[i];
  record->orientation = {T.rotation().w(), T.rotation().x(), T.rotation().y(), T.rotation().z()};
  const Eigen::Matrix<double, 6, 6> C = CameraCovariance();
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) record->covariance[static_cast<std::size_t>(6 * r + c)] = C(r, c);
  }
  record->odom_x = odom_.x;
  record->odom_y = odom_.y;
  record->odom_theta = odom_.theta;
  record->flags |= stats.flags;
}

}  // namespace soi::cart::tracking
