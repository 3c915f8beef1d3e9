#include "soi/host/calibration/bundle.hpp"

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "residuals.hpp"
#include "solver_history.hpp"

namespace soi::calib {

namespace {

using Clock = internal::SolveClock;
using internal::HistoryCallback;
using internal::Seconds;
using Params = std::array<double, 6>;

// Runs fn(i) for i in [0, n) on `threads` threads.
template <typename Fn>
void ParallelFor(int n, int threads, const Fn& fn) {
  std::atomic<int> next{0};
  auto work = [&] {
    for (int i = next++; i < n; i = next++) fn(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, n); ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

ceres::LossFunction* MakeLoss(const BundleOptions& o) {
  switch (o.loss) {
    case RobustLoss::kHuber: return new ceres::HuberLoss(o.loss_scale);
    case RobustLoss::kCauchy: return new ceres::CauchyLoss(o.loss_scale);
    case RobustLoss::kNone: break;
  }
  return nullptr;
}

struct State {
  std::vector<Params> poses, tags;
  double height = 0;
};

// The joint objective over a State (which it borrows and reads at every Evaluate).
class JointProblem {
 public:
  JointProblem(const CalibrationProblem& p, const internal::PointProjector& cam,
               const BundleOptions& o, State* s, BundleSummary* summary)
      : problem_(Options()) {
    const size_t nf = p.frames.size();
    frame_observed_.assign(nf, false);
    std::vector<bool> tag_observed(p.fiducials.size(), false);
    for (const Observation& ob : p.observations) {
      const FiducialPrior& f = p.fiducials[static_cast<size_t>(ob.fiducial)];
      internal::BundleReprojection res(&cam, CornerInTag(ob.corner, f.size), ob.pixel, ob.sigma_px);
      double r[2];
      double* pose = s->poses[static_cast<size_t>(ob.frame)].data();
      double* tag = s->tags[static_cast<size_t>(ob.fiducial)].data();
      if (!res(pose, tag, r) || !std::isfinite(r[0] + r[1])) {
        ++summary->observations_dropped;
        continue;
      }
      reprojection_.push_back(problem_.AddResidualBlock(
          new ceres::AutoDiffCostFunction<internal::BundleReprojection, 2, 6, 6>(
              new internal::BundleReprojection(res)),
          MakeLoss(o), pose, tag));
      sigmas_.push_back(ob.sigma_px);
      frame_observed_[static_cast<size_t>(ob.frame)] = true;
      tag_observed[static_cast<size_t>(ob.fiducial)] = true;
    }
    std::vector<bool> linked(nf, false);
    if (o.use_odometry) {
      for (size_t i = 0; i + 1 < nf; ++i) {
        const Frame &a = p.frames[i], &b = p.frames[i + 1];
        if (!a.has_odometry || !b.has_odometry) continue;
        const SE2d d = a.odometry.inverse() * b.odometry;
        const double dist = std::hypot(d.x, d.y);
        const double sxy = std::max(o.odometry_sigma_min_m, o.odometry_sigma_fraction * dist);
        const double sth = std::max(o.odometry_sigma_min_rad, o.odometry_sigma_rad_per_m * dist);
        problem_.AddResidualBlock(
            new ceres::AutoDiffCostFunction<internal::OdometryFactor, 3, 6, 6>(
                new internal::OdometryFactor(d, sxy, sth)),
            nullptr, s->poses[i].data(), s->poses[i + 1].data());
        linked[i] = linked[i + 1] = true;
      }
    }
    for (size_t i = 0; i < nf; ++i) {
      double* pose = s->poses[i].data();
      if (!frame_observed_[i] && !linked[i]) {
        ++summary->frames_unconstrained;
        continue;
      }
      if (o.planar_weight > 0) {
        problem_.AddResidualBlock(
            new ceres::AutoDiffCostFunction<internal::PlanarMotionPrior, 3, 6, 1>(
                new internal::PlanarMotionPrior(o.planar_sigma_height_m / o.planar_weight,
                                                o.planar_sigma_tilt_rad / o.planar_weight)),
            nullptr, pose, &s->height);
      }
      free_frames_.push_back(static_cast<int>(i));
    }
    if (o.gauge == Gauge::kFirstPose && problem_.HasParameterBlock(s->poses[0].data())) {
      problem_.SetParameterBlockConstant(s->poses[0].data());
      first_fixed_ = true;
    }
    for (size_t j = 0; j < p.fiducials.size(); ++j) {
      if (!tag_observed[j]) {
        ++summary->fiducials_unobserved;
        continue;
      }
      const FiducialPrior& f = p.fiducials[j];
      double* tag = s->tags[j].data();
      if (o.fit_fiducials) {
        problem_.AddResidualBlock(
            new ceres::AutoDiffCostFunction<internal::FiducialPoseFactor, 6, 6>(
                new internal::FiducialPoseFactor(f.T_world_tag, f.sigma_position_m,
                                                 f.sigma_rotation_rad)),
            nullptr, tag);
      } else {
        problem_.SetParameterBlockConstant(tag);
      }
    }
  }

  ceres::Problem& problem() { return problem_; }
  const std::vector<int>& free_frames() const { return free_frames_; }
  bool first_fixed() const { return first_fixed_; }

  double Cost() {
    double cost = 0;
    problem_.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
    return cost;
  }
  // Per-axis reprojection RMS (pixels) and per-corner error magnitudes.
  double RmsPx(std::vector<double>* per_corner) {
    if (reprojection_.empty()) return 0;
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = reprojection_;
    eo.apply_loss_function = false;
    std::vector<double> r;
    problem_.Evaluate(eo, nullptr, &r, nullptr, nullptr);
    double sum2 = 0;
    if (per_corner != nullptr) per_corner->clear();
    for (size_t i = 0; i < sigmas_.size(); ++i) {
      const double ex = r[2 * i] * sigmas_[i], ey = r[2 * i + 1] * sigmas_[i];
      sum2 += ex * ex + ey * ey;
      if (per_corner != nullptr) per_corner->push_back(std::hypot(ex, ey));
    }
    return std::sqrt(sum2 / (2.0 * static_cast<double>(sigmas_.size())));
  }

 private:
  static ceres::Problem::Options Options() {
    ceres::Problem::Options po;
    po.enable_fast_removal = false;
    return po;
  }
  ceres::Problem problem_;
  std::vector<ceres::ResidualBlockId> reprojection_;
  std::vector<double> sigmas_;
  std::vector<bool> frame_observed_;
  std::vector<int> free_frames_;
  bool first_fixed_ = false;
};

LinearSolver ChooseSolver(const BundleOptions& o, int frames) {
  if (o.linear_solver != LinearSolver::kAuto) return o.linear_solver;
  if (frames <= o.dense_schur_max_frames) return LinearSolver::kDenseSchur;
  if (frames <= o.sparse_schur_max_frames) return LinearSolver::kSparseSchur;
  return LinearSolver::kIterativeSchur;
}

ceres::Solver::Options SmallSolveOptions() {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 20;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.function_tolerance = 1e-9;
  return so;
}

// Alternation, pose step: each frame from the fiducials alone (tags and height held).
void PoseStep(const CalibrationProblem& p, const internal::PointProjector& cam,
              const BundleOptions& o, const std::vector<std::vector<int>>& obs_of_frame, State* s) {
  const int nf = static_cast<int>(p.frames.size());
  ParallelFor(nf, o.num_threads, [&](int i) {
    const std::vector<int>& list = obs_of_frame[static_cast<size_t>(i)];
    if (list.empty()) return;
    ceres::Problem::Options po;
    ceres::Problem prob(po);
    double* pose = s->poses[static_cast<size_t>(i)].data();
    double height = s->height;
    // Held blocks are copied: Ceres writes every block back, and other threads read the tags.
    std::vector<Params> tags;
    std::vector<int> tag_of;
    tags.reserve(list.size());
    int n = 0;
    for (int k : list) {
      const Observation& ob = p.observations[static_cast<size_t>(k)];
      const FiducialPrior& f = p.fiducials[static_cast<size_t>(ob.fiducial)];
      internal::BundleReprojection res(&cam, CornerInTag(ob.corner, f.size), ob.pixel, ob.sigma_px);
      if (tag_of.empty() || tag_of.back() != ob.fiducial) {
        tag_of.push_back(ob.fiducial);
        tags.push_back(s->tags[static_cast<size_t>(ob.fiducial)]);
      }
      double* tag = tags.back().data();
      double r[2];
      if (!res(pose, tag, r) || !std::isfinite(r[0] + r[1])) continue;
      prob.AddResidualBlock(new ceres::AutoDiffCostFunction<internal::BundleReprojection, 2, 6, 6>(
                                new internal::BundleReprojection(res)),
                            MakeLoss(o), pose, tag);
      prob.SetParameterBlockConstant(tag);
      ++n;
    }
    if (n == 0) return;
    if (o.planar_weight > 0) {
      prob.AddResidualBlock(
          new ceres::AutoDiffCostFunction<internal::PlanarMotionPrior, 3, 6, 1>(
              new internal::PlanarMotionPrior(o.planar_sigma_height_m / o.planar_weight,
                                              o.planar_sigma_tilt_rad / o.planar_weight)),
          nullptr, pose, &height);
      prob.SetParameterBlockConstant(&height);
    }
    ceres::Solver::Summary summary;
    ceres::Solve(SmallSolveOptions(), &prob, &summary);
  });
  // Frames without corners follow the odometry from their predecessor.
  for (int i = 1; i < nf; ++i) {
    const Frame &a = p.frames[static_cast<size_t>(i - 1)], &b = p.frames[static_cast<size_t>(i)];
    if (!obs_of_frame[static_cast<size_t>(i)].empty() || !a.has_odometry || !b.has_odometry) {
      continue;
    }
    const SE2d d = a.odometry.inverse() * b.odometry;
    const SE3d prev = internal::ParamsToPose(s->poses[static_cast<size_t>(i - 1)].data());
    const SE3d next = prev * geom::LiftToSE3(d, 0.0);
    internal::PoseToParams(next, s->poses[static_cast<size_t>(i)].data());
  }
}

// Alternation, fiducial step: each tag from the selected frames (poses held) and its prior.
void FiducialStep(const CalibrationProblem& p, const internal::PointProjector& cam,
                  const BundleOptions& o, const std::vector<std::vector<int>>& obs_of_tag,
                  const std::vector<bool>& selected, State* s) {
  if (!o.fit_fiducials) return;
  const int nt = static_cast<int>(p.fiducials.size());
  ParallelFor(nt, o.num_threads, [&](int j) {
    const std::vector<int>& all = obs_of_tag[static_cast<size_t>(j)];
    if (all.empty()) return;
    std::vector<int> use;
    std::vector<int> frames_used;
    for (int k : all) {
      const int fr = p.observations[static_cast<size_t>(k)].frame;
      if (!selected[static_cast<size_t>(fr)]) continue;
      use.push_back(k);
      if (frames_used.empty() || frames_used.back() != fr) frames_used.push_back(fr);
    }
    // A tag seen from fewer than two selected frames uses every frame that sees it.
    if (frames_used.size() < 2) use = all;
    const FiducialPrior& f = p.fiducials[static_cast<size_t>(j)];
    ceres::Problem prob;
    double* tag = s->tags[static_cast<size_t>(j)].data();
    std::vector<Params> poses;
    std::vector<int> pose_of;
    poses.reserve(use.size());
    for (int k : use) {
      const Observation& ob = p.observations[static_cast<size_t>(k)];
      if (pose_of.empty() || pose_of.back() != ob.frame) {
        pose_of.push_back(ob.frame);
        poses.push_back(s->poses[static_cast<size_t>(ob.frame)]);
      }
      double* pose = poses.back().data();
      internal::BundleReprojection res(&cam, CornerInTag(ob.corner, f.size), ob.pixel, ob.sigma_px);
      double r[2];
      if (!res(pose, tag, r) || !std::isfinite(r[0] + r[1])) continue;
      prob.AddResidualBlock(new ceres::AutoDiffCostFunction<internal::BundleReprojection, 2, 6, 6>(
                                new internal::BundleReprojection(res)),
                            MakeLoss(o), pose, tag);
      prob.SetParameterBlockConstant(pose);
    }
    prob.AddResidualBlock(new ceres::AutoDiffCostFunction<internal::FiducialPoseFactor, 6, 6>(
                              new internal::FiducialPoseFactor(f.T_world_tag, f.sigma_position_m,
                                                               f.sigma_rotation_rad)),
                          nullptr, tag);
    ceres::Solver::Summary summary;
    ceres::Solve(SmallSolveOptions(), &prob, &summary);
  });
}

// d(rotation vector, camera frame) / d(angle-axis parameters): the right Jacobian of SO(3).
Eigen::Matrix3d RightJacobian(const Vec3d& w) {
  const double th = w.norm();
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  if (th < 1e-8) return Eigen::Matrix3d::Identity() - 0.5 * W;
  return Eigen::Matrix3d::Identity() - (1 - std::cos(th)) / (th * th) * W +
         (th - std::sin(th)) / (th * th * th) * W * W;
}

bool AllFinite(const State& s) {
  for (const Params& p : s.poses) {
    for (double v : p) {
      if (!std::isfinite(v)) return false;
    }
  }
  for (const Params& p : s.tags) {
    for (double v : p) {
      if (!std::isfinite(v)) return false;
    }
  }
  return std::isfinite(s.height);
}

}  // namespace

const char* BundleStrategyName(BundleStrategy s) {
  return s == BundleStrategy::kJoint ? "joint" : "alternation";
}

const char* LinearSolverName(LinearSolver s) {
  switch (s) {
    case LinearSolver::kAuto: return "auto";
    case LinearSolver::kDenseSchur: return "dense_schur";
    case LinearSolver::kSparseSchur: return "sparse_schur";
    case LinearSolver::kIterativeSchur: return "iterative_schur";
  }
  return "?";
}

bool ParseBundleStrategy(const std::string& name, BundleStrategy* out) {
  if (name == "joint") {
    *out = BundleStrategy::kJoint;
  } else if (name == "alternation") {
    *out = BundleStrategy::kAlternation;
  } else {
    return false;
  }
  return true;
}

bool ParseLinearSolver(const std::string& name, LinearSolver* out) {
  for (LinearSolver s : {LinearSolver::kAuto, LinearSolver::kDenseSchur, LinearSolver::kSparseSchur,
                         LinearSolver::kIterativeSchur}) {
    if (name == LinearSolverName(s)) {
      *out = s;
      return true;
    }
  }
  return false;
}

bool ParseRobustLoss(const std::string& name, RobustLoss* out) {
  if (name == "none") {
    *out = RobustLoss::kNone;
  } else if (name == "huber") {
    *out = RobustLoss::kHuber;
  } else if (name == "cauchy") {
    *out = RobustLoss::kCauchy;
  } else {
    return false;
  }
  return true;
}

bool BundleOptions::IsValid(std::string* error) const {
  auto fail = [&](std::string m) {
    if (error != nullptr) *error = std::move(m);
    return false;
  };
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (dense_schur_max_frames < 0 || sparse_schur_max_frames < dense_schur_max_frames) {
    return fail("dense_schur_max_frames, sparse_schur_max_frames: expected 0 <= dense <= sparse");
  }
  if (loss != RobustLoss::kNone && !positive(loss_scale)) {
    return fail("loss_scale: expected a positive scale (in detection sigmas)");
  }
  if (!(planar_weight >= 0) || !std::isfinite(planar_weight)) {
    return fail("planar_weight: expected a finite weight >= 0 (0 turns the prior off)");
  }
  if (!positive(planar_sigma_height_m) || !positive(planar_sigma_tilt_rad)) {
    return fail("planar_sigma_height_m, planar_sigma_tilt_rad: expected positive values");
  }
  if (!(odometry_sigma_fraction >= 0) || !positive(odometry_sigma_min_m) ||
      !(odometry_sigma_rad_per_m >= 0) || !positive(odometry_sigma_min_rad)) {
    return fail("odometry sigmas: expected fractions >= 0 and positive minimums");
  }
  if (max_iterations < 1) return fail("max_iterations: expected at least 1");
  if (!positive(function_tolerance)) return fail("function_tolerance: expected a positive value");
  if (num_threads < 1) return fail("num_threads: expected at least 1");
  if (strategy == BundleStrategy::kAlternation) {
    if (alternation_rounds < 1) return fail("alternation_rounds: expected at least 1");
    if (!(alternation_pose_fraction > 0 && alternation_pose_fraction <= 1)) {
      return fail("alternation_pose_fraction: expected a fraction in (0, 1]");
    }
  }
  if (covariance_frames < -1) return fail("covariance_frames: expected -1 (all), 0 or a count");
  return true;
}

std::string BundleSummary::BriefReport() const {
  return fmt::format(
      "bundle ({}, {}): {} frames, {} fiducials, {} corners ({} dropped, {} rejected); cost "
      "{:.6g} -> {:.6g}, RMS {:.3f} -> {:.3f} px, {} iterations, {:.2f} s; {}{}",
      BundleStrategyName(strategy), linear_solver, frames, fiducials, observations,
      observations_dropped, rejected.total(), initial_cost, final_cost, initial_rms_px, rms_px,
      iterations, time_s, message,
      covariance_ok || covariances.empty() ? "" : "; covariance: " + covariance_message);
}

BundleResult BundleAdjust(const CalibrationProblem& p, const BundleOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument("BundleOptions: " + error);
  if (p.frames.empty()) throw std::invalid_argument("BundleAdjust: the problem has no frames");
  auto cam_or = camera::CreateCameraModel(p.camera);
  if (!cam_or.ok()) {
    throw std::invalid_argument("BundleAdjust: camera: " + cam_or.status().message());
  }
  const internal::PointProjector cam(*cam_or.value());
  const auto start = Clock::now();

  BundleResult result;
  BundleSummary& sum = result.summary;
  sum.strategy = o.strategy;
  sum.frames = static_cast<int>(p.frames.size());
  sum.fiducials = static_cast<int>(p.fiducials.size());
  sum.observations = static_cast<int>(p.observations.size());
  sum.rejected = p.rejected;

  State s;
  s.poses.resize(p.frames.size());
  s.tags.resize(p.fiducials.size());
  for (size_t i = 0; i < p.frames.size(); ++i) {
    internal::PoseToParams(p.frames[i].T_world_camera, s.poses[i].data());
    s.height += p.frames[i].T_world_camera.translation().z() / static_cast<double>(p.frames.size());
  }
  for (size_t j = 0; j < p.fiducials.size(); ++j) {
    internal::PoseToParams(p.fiducials[j].T_world_tag, s.tags[j].data());
  }

  JointProblem joint(p, cam, o, &s, &sum);
  sum.initial_cost = joint.Cost();
  sum.initial_rms_px = joint.RmsPx(nullptr);
  sum.cost_history.push_back({"start", 0, Seconds(start), sum.initial_cost});

  if (o.strategy == BundleStrategy::kJoint) {
    const LinearSolver ls = ChooseSolver(o, static_cast<int>(joint.free_frames().size()));
    ceres::Solver::Options so;
    switch (ls) {
      case LinearSolver::kDenseSchur: so.linear_solver_type = ceres::DENSE_SCHUR; break;
      case LinearSolver::kSparseSchur: so.linear_solver_type = ceres::SPARSE_SCHUR; break;
      default:
        so.linear_solver_type = ceres::ITERATIVE_SCHUR;
        so.preconditioner_type = ceres::SCHUR_JACOBI;
        break;
    }
    sum.linear_solver = ceres::LinearSolverTypeToString(so.linear_solver_type);
    so.max_num_iterations = o.max_iterations;
    so.function_tolerance = o.function_tolerance;
    so.num_threads = o.num_threads;
    so.logging_type = ceres::SILENT;
    HistoryCallback history("joint", start, &sum.cost_history, &o.on_iteration);
    so.callbacks.push_back(&history);
    ceres::Solver::Summary cs;
    ceres::Solve(so, &joint.problem(), &cs);
    sum.usable = cs.IsSolutionUsable();
    sum.converged = cs.termination_type == ceres::CONVERGENCE;
    sum.message = cs.message;
    sum.iterations = static_cast<int>(cs.iterations.size()) - 1;
  } else {
    sum.linear_solver = "DENSE_QR per block";
    std::vector<std::vector<int>> obs_of_frame(p.frames.size()), obs_of_tag(p.fiducials.size());
    for (size_t k = 0; k < p.observations.size(); ++k) {
      obs_of_frame[static_cast<size_t>(p.observations[k].frame)].push_back(static_cast<int>(k));
      obs_of_tag[static_cast<size_t>(p.observations[k].fiducial)].push_back(static_cast<int>(k));
    }
    // About a fraction of the observing frames, evenly spread over the run.
    std::vector<bool> selected(p.frames.size(), false);
    const double stride = 1.0 / o.alternation_pose_fraction;
    double next = 0;
    int seen = 0;
    for (size_t i = 0; i < p.frames.size(); ++i) {
      if (obs_of_frame[i].empty()) continue;
      if (seen >= next) {
        selected[i] = true;
        next += stride;
      }
      ++seen;
    }
    const bool first_fixed = joint.first_fixed();
    const Params first = s.poses[0];
    for (int round = 0; round < o.alternation_rounds; ++round) {
      PoseStep(p, cam, o, obs_of_frame, &s);
      if (first_fixed) s.poses[0] = first;
      if (o.planar_weight > 0) {
        // The shared height: the mean over the observing frames.
        double z = 0;
        int n = 0;
        for (size_t i = 0; i < p.frames.size(); ++i) {
          if (obs_of_frame[i].empty()) continue;
          z += s.poses[i][5];
          ++n;
        }
        if (n > 0) s.height = z / n;
      }
      sum.cost_history.push_back({"poses", round + 1, Seconds(start), joint.Cost()});
      if (o.on_iteration) o.on_iteration(sum.cost_history.back());
      FiducialStep(p, cam, o, obs_of_tag, selected, &s);
      sum.cost_history.push_back({"fiducials", round + 1, Seconds(start), joint.Cost()});
      if (o.on_iteration) o.on_iteration(sum.cost_history.back());
    }
    PoseStep(p, cam, o, obs_of_frame, &s);
    if (first_fixed) s.poses[0] = first;
    sum.cost_history.push_back({"poses", o.alternation_rounds + 1, Seconds(start), joint.Cost()});
    sum.iterations = 2 * o.alternation_rounds + 1;
    sum.usable = true;
    sum.converged = true;
    sum.message = fmt::format("{} alternation rounds and a last pose step", o.alternation_rounds);
  }
  if (!AllFinite(s)) {
    sum.usable = false;
    sum.converged = false;
    sum.message += "; the estimate is not finite";
  }
  sum.final_cost = joint.Cost();
  sum.rms_px = joint.RmsPx(&result.residuals_px);
  sum.time_s = Seconds(start);

  // Marginal covariance of a spread of frames, from the joint problem at the estimate.
  const std::vector<int>& free = joint.free_frames();
  std::vector<int> cov_frames;
  if (o.covariance_frames != 0 && sum.usable && !free.empty()) {
    const size_t want = o.covariance_frames < 0
                            ? free.size()
                            : std::min(free.size(), static_cast<size_t>(o.covariance_frames));
    for (size_t k = 0; k < want; ++k) {
      const int f = free[(k * free.size()) / want];
      if (joint.first_fixed() && f == 0) continue;
      cov_frames.push_back(f);
    }
  }
  if (!cov_frames.empty()) {
    const auto t0 = Clock::now();
    ceres::Covariance::Options co;
    co.num_threads = o.num_threads;
    co.algorithm_type = ceres::SPARSE_QR;
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> blocks;
    for (int f : cov_frames) {
      blocks.emplace_back(s.poses[static_cast<size_t>(f)].data(),
                          s.poses[static_cast<size_t>(f)].data());
    }
    if (covariance.Compute(blocks, &joint.problem())) {
      sum.covariance_ok = true;
      for (int f : cov_frames) {
        const double* pose = s.poses[static_cast<size_t>(f)].data();
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
        covariance.GetCovarianceBlock(pose, pose, c.data());
        // Ambient (w, t) -> (t, camera-frame rotation vector).
        Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Zero();
        j.block<3, 3>(0, 3) = Eigen::Matrix3d::Identity();
        j.block<3, 3>(3, 0) = RightJacobian(Vec3d(pose[0], pose[1], pose[2]));
        PoseCovariance pc;
        pc.frame = f;
        pc.covariance = j * c * j.transpose();
        if (!pc.covariance.allFinite()) {
          sum.covariance_ok = false;
          sum.covariance_message = fmt::format("frame {}: covariance not finite", f);
          break;
        }
        sum.covariances.push_back(pc);
      }
    } else {
      sum.covariance_message =
          "the Jacobian is rank deficient: some pose is not determined (too few or degenerate "
          "fiducials); no covariance is reported";
    }
    sum.covariance_time_s = Seconds(t0);
  }

  result.poses.resize(p.frames.size());
  for (size_t i = 0; i < p.frames.size(); ++i)
    result.poses[i] = internal::ParamsToPose(s.poses[i].data());
  result.fiducials.resize(p.fiducials.size());
  for (size_t j = 0; j < p.fiducials.size(); ++j) {
    result.fiducials[j] = internal::ParamsToPose(s.tags[j].data());
  }
  result.camera_height_m = s.height;
  return result;
}

}  // namespace soi::calib
