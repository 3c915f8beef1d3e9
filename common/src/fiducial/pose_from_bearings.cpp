#include "soi/common/fiducial/pose_from_bearings.hpp"

#include <ceres/tiny_solver.h>
#include <ceres/tiny_solver_autodiff_function.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace soi::fiducial {
namespace {

// Sum of bearing residuals for TinySolver; `huber` <= 0 turns the robust loss off. The Huber
// loss enters as a rescaled residual (sqrt of rho), so the solver minimises the robust cost.
struct BearingCost {
  const FiducialMap* map;
  const geom::SE3d* T_cart_camera;
  const std::vector<Bearing>* bearings;
  geom::Vec2d origin;
  double huber;
  int NumResiduals() const { return 2 * static_cast<int>(bearings->size()); }
  template <typename T>
  bool operator()(const T* x, T* residuals) const {
    using std::sqrt;
    for (std::size_t i = 0; i < bearings->size(); ++i) {
      const Bearing& b = (*bearings)[i];
      Eigen::Matrix<T, 2, 1> r =
          BearingResidual(x, (*map)[static_cast<std::size_t>(b.map_index)].Point(b.corner),
                          *T_cart_camera, b.direction, b.sigma_rad, origin);
      if (huber > 0) {
        const T s2 = r.squaredNorm();
        if (s2 > T(huber * huber)) {
          const T s = sqrt(s2);
          r *= sqrt(T(2 * huber) * s - T(huber * huber)) / s;
        }
      }
      residuals[2 * i] = r[0];
      residuals[2 * i + 1] = r[1];
    }
    return true;
  }
};

using CostFunction = ceres::TinySolverAutoDiffFunction<BearingCost, Eigen::Dynamic, 3>;

}  // namespace

Status PoseFromBearingsOptions::Validate() const {
  if (!(huber_sigmas > 0)) return InvalidArgument("pose from bearings: huber_sigmas must be > 0");
  if (!(outlier_sigmas > huber_sigmas)) {
    return InvalidArgument("pose from bearings: outlier_sigmas must exceed huber_sigmas");
  }
  if (max_iterations < 1) return InvalidArgument("pose from bearings: max_iterations must be >= 1");
  if (max_pairs < 1) return InvalidArgument("pose from bearings: max_pairs must be >= 1");
  if (!(max_relative_sigma > 0)) {
    return InvalidArgument("pose from bearings: max_relative_sigma must be > 0");
  }
  return Status::Ok();
}

Result<geom::SE2d> PoseFromBearingPair(const FiducialMap& map, const geom::SE3d& T_cart_camera,
                                       const Bearing& a, const Bearing& b) {
  const geom::Mat3d R = T_cart_camera.rotationMatrix();
  const geom::Vec3d& o = T_cart_camera.translation();
  geom::Vec2d P[2], F[2];
  const Bearing* in[2] = {&a, &b};
  for (int k = 0; k < 2; ++k) {
    const Bearing& br = *in[k];
    if (br.map_index < 0 || static_cast<std::size_t>(br.map_index) >= map.size()) {
      return InvalidArgument("bearing pair: map index " + std::to_string(br.map_index) +
                             " is not in the fiducial map");
    }
    if (!br.direction.allFinite() || br.direction.norm() < 1e-12) {
      return FailedPrecondition("bearing pair: direction is not finite or zero");
    }
    const MappedFiducial& f = map[static_cast<std::size_t>(br.map_index)];
    const geom::Vec3d point = f.Point(br.corner);
    const geom::Vec3d d = R * br.direction.normalized();
    const double dz = point.z() - o.z();
    // Range from elevation needs the fiducial clearly above or below the camera, on the side
    // the ray points to.
    if (std::abs(dz) < 1e-3 || d.z() * dz <= 0 || std::abs(d.z()) < 1e-6) {
      return FailedPrecondition("bearing pair: fiducial " + std::to_string(f.id) +
                                " gives no range from elevation (height difference " +
                                std::to_string(dz) + " m, ray z " + std::to_string(d.z()) + ")");
    }
    P[k] = o.head<2>() + (dz / d.z()) * d.head<2>();
    F[k] = point.head<2>();
  }
  const geom::Vec2d vp = P[1] - P[0], vf = F[1] - F[0];
  if (vp.norm() < 1e-9 || vf.norm() < 1e-9) {
    return FailedPrecondition("bearing pair: the two points coincide on the floor plan");
  }
  const double theta = std::atan2(vf.y(), vf.x()) - std::atan2(vp.y(), vp.x());
  const Eigen::Rotation2Dd rot(theta);
  const geom::Vec2d t = 0.5 * (F[0] + F[1]) - rot * (0.5 * (P[0] + P[1]));
  return geom::SE2d{t.x(), t.y(), geom::SE2d::WrapAngle(theta)};
}

PoseFromBearings::PoseFromBearings(const FiducialMap& map, const geom::SE3d& T_cart_camera,
                                   PoseFromBearingsOptions options)
    : map_(&map), T_cart_camera_(T_cart_camera), options_(options) {}

bool PoseFromBearings::Usable(const Bearing& b) const {
  return b.map_index >= 0 && static_cast<std::size_t>(b.map_index) < map_->size() &&
         b.corner >= -1 && b.corner < kCornersPerTag && b.direction.allFinite() &&
         b.direction.norm() > 1e-12 && std::isfinite(b.sigma_rad) && b.sigma_rad > 0;
}

Result<PlanarPoseEstimate> PoseFromBearings::Estimate(std::span<const Bearing> bearings) {
  SOI_RETURN_IF_ERROR(options_.Validate());
  last_refused_.reset();
  usable_.clear();
  int non_finite = 0;
  for (const Bearing& b : bearings) {
    if (Usable(b)) {
      usable_.push_back(b);
    } else {
      ++non_finite;
    }
  }
  // Hypotheses from pairs, scored by a truncated quadratic over every bearing.
  const double cap = options_.outlier_sigmas * options_.outlier_sigmas;
  // The few best hypotheses are refined (a poor pair, e.g. nearly collinear, can score best
  // yet start the solver in the wrong basin); the refined fit with most inliers wins.
  constexpr int kKeep = 4;
  std::array<std::pair<double, geom::SE2d>, kKeep> best;
  best.fill({1e300, geom::SE2d{}});
  int pairs = 0;
  for (std::size_t i = 0; i < usable_.size() && pairs < options_.max_pairs; ++i) {
    for (std::size_t j = i + 1; j < usable_.size() && pairs < options_.max_pairs; ++j) {
      // Two corners of one tag make a pair too (one tag is enough for a fix); a point twice
      // does not.
      if (usable_[i].map_index == usable_[j].map_index && usable_[i].corner == usable_[j].corner)
        continue;
      auto hyp = PoseFromBearingPair(*map_, T_cart_camera_, usable_[i], usable_[j]);
      if (!hyp.ok()) continue;
      ++pairs;
      const double x[3] = {0, 0, hyp->theta};
      const geom::Vec2d origin(hyp->x, hyp->y);
      double cost = 0;
      for (const Bearing& b : usable_) {
        cost += std::min(
            cap, BearingResidual(x, (*map_)[static_cast<std::size_t>(b.map_index)].Point(b.corner),
                                 T_cart_camera_, b.direction, b.sigma_rad, origin)
                     .squaredNorm());
      }
      if (cost < best.back().first) {
        best.back() = {cost, *hyp};
        std::sort(best.begin(), best.end(),
                  [](const auto& l, const auto& r) { return l.first < r.first; });
      }
    }
  }
  if (pairs == 0) {
    return FailedPrecondition("pose from bearings: " + std::to_string(usable_.size()) +
                              " usable bearings (" + std::to_string(non_finite) +
                              " not finite or unmapped) give no closed-form pair; need two to "
                              "distinct points above or below the camera (two tags' centres or "
                              "one tag's corners)");
  }
  Result<PlanarPoseEstimate> refined = FailedPrecondition("pose from bearings: no hypothesis");
  for (int k = 0; k < std::min(kKeep, pairs); ++k) {
    auto r = Refine(usable_, best[static_cast<std::size_t>(k)].second);
    if (r.ok() && (!refined.ok() || r->inliers > refined->inliers ||
                   (r->inliers == refined->inliers && r->rms_sigmas < refined->rms_sigmas))) {
      refined = std::move(r);
    } else if (!r.ok() && !refined.ok() && k == 0) {
      refined = std::move(r);
    }
  }
  if (refined.ok()) {
    refined->non_finite += non_finite;
    last_refused_.reset();
  }
  return refined;
}

Result<PlanarPoseEstimate> PoseFromBearings::Refine(std::span<const Bearing> bearings,
                                                    const geom::SE2d& initial) {
  SOI_RETURN_IF_ERROR(options_.Validate());
  if (!std::isfinite(initial.x) || !std::isfinite(initial.y) || !std::isfinite(initial.theta)) {
    return InvalidArgument("pose from bearings: initial pose is not finite");
  }
  std::vector<Bearing> used;
  used.reserve(bearings.size());
  int non_finite = 0;
  for (const Bearing& b : bearings) {
    if (Usable(b)) {
      used.push_back(b);
    } else {
      ++non_finite;
    }
  }
  auto too_few = [&](const char* what) {
    return FailedPrecondition("pose from bearings: " + std::to_string(used.size()) + " " + what +
                              " bearings (" + std::to_string(non_finite) +
                              " rejected as not finite or unmapped); need at least 2");
  };
  if (used.size() < 2) return too_few("usable");
  const geom::Vec2d origin(initial.x, initial.y);
  Eigen::Vector3d x(0, 0, initial.theta);
  ceres::TinySolver<CostFunction> solver;
  solver.options.max_num_iterations = options_.max_iterations;
  {
    BearingCost cost{map_, &T_cart_camera_, &used, origin, options_.huber_sigmas};
    CostFunction f(cost);
    solver.Solve(f, &x);
  }
  // Outliers out, then a plain least-squares fit of the inliers.
  int outliers = 0;
  std::vector<Bearing> inliers;
  inliers.reserve(used.size());
  for (const Bearing& b : used) {
    const double r =
        BearingResidual(x.data(), (*map_)[static_cast<std::size_t>(b.map_index)].Point(b.corner),
                        T_cart_camera_, b.direction, b.sigma_rad, origin)
            .norm();
    if (r <= options_.outlier_sigmas) {
      inliers.push_back(b);
    } else {
      ++outliers;
    }
  }
  used.swap(inliers);
  if (used.size() < 2) return too_few("inlier");
  BearingCost cost{map_, &T_cart_camera_, &used, origin, 0.0};
  CostFunction f(cost);
  solver.Solve(f, &x);
  Eigen::VectorXd r(f.NumResiduals());
  Eigen::Matrix<double, Eigen::Dynamic, 3> J(f.NumResiduals(), 3);
  f(x.data(), r.data(), J.data());
  if (!r.allFinite() || !J.allFinite()) {
    return Internal("pose from bearings: non-finite residuals at the solution");
  }
  const Eigen::Matrix3d info = J.transpose() * J;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(info);
  const double lmin = eig.eigenvalues()[0], lmax = eig.eigenvalues()[2];
  if (!(lmin > 1e-12 * lmax) || !(lmax > 0)) {
    return FailedPrecondition(
        "pose from bearings: the bearings do not constrain the pose "
        "(information eigenvalues " +
        std::to_string(lmin) + " .. " + std::to_string(lmax) + ")");
  }
  const int m = static_cast<int>(r.size());
  const double chi2 = r.squaredNorm();
  const double dof = std::max(1, m - 3);
  PlanarPoseEstimate est;
  est.pose = {origin.x() + x[0], origin.y() + x[1], geom::SE2d::WrapAngle(x[2])};
  est.covariance = eig.eigenvectors() * eig.eigenvalues().cwiseInverse().asDiagonal() *
                   eig.eigenvectors().transpose();
  est.covariance *= std::max(1.0, chi2 / dof);
  double range = 0;
  for (const Bearing& b : used) {
    range += ((*map_)[static_cast<std::size_t>(b.map_index)].Point(b.corner).head<2>() -
              est.pose.translation())
                 .norm();
  }
  range /= static_cast<double>(used.size());
  const double sigma_xy =
      std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(est.covariance.topLeftCorner<2, 2>())
                    .eigenvalues()[1]);
  est.inliers = static_cast<int>(used.size());
  est.outliers = outliers;
  est.non_finite = non_finite;
  est.rms_sigmas = std::sqrt(chi2 / m);
  if (!(sigma_xy <= options_.max_relative_sigma * std::max(range, 1.0))) {
    last_refused_ = est;
    return FailedPrecondition("pose from bearings: weak geometry, horizontal sigma " +
                              std::to_string(sigma_xy) + " m at a mean range of " +
                              std::to_string(range) + " m (limit " +
                              std::to_string(options_.max_relative_sigma) + " of the range)");
  }
  last_refused_.reset();
  return est;
}

}  // namespace soi::fiducial
