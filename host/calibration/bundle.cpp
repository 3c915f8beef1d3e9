#include "soi/host/calibration/bundle.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <stdexcept>

#include "residuals.hpp"
#include "solver_history.hpp"

namespace soi::calib {

namespace {

using Clock = internal::SolveClock;
using internal::HistoryCallback;
using internal::Seconds;
using Params = std::array<double, 6>;

ceres::LossFunction* MakeLoss(const BundleOptions& o) {
  switch (o.loss) {
    case RobustLoss::kHuber: return new ceres::HuberLoss(o.loss_scale);
    case RobustLoss::kCauchy: return new ceres::CauchyLoss(o.loss_scale);
    case RobustLoss::kNone: break;
  }
  return nullptr;
}

// The surveyed pose of a tag as a prior, robust so that a mis-recorded tag (a misread tape) gives
// way to what the images say instead of bending the poses that see it.
void AddFiducialPrior(ceres::Problem* problem, const FiducialPrior& f, const BundleOptions& o,
                      double* tag) {
  ceres::LossFunction* loss = nullptr;
  if (o.prior_loss == RobustLoss::kHuber) loss = new ceres::HuberLoss(o.prior_loss_scale);
  if (o.prior_loss == RobustLoss::kCauchy) loss = new ceres::CauchyLoss(o.prior_loss_scale);
  problem->AddResidualBlock(new ceres::AutoDiffCostFunction<internal::FiducialPoseFactor, 6, 6>(
                                new internal::FiducialPoseFactor(f.T_world_tag, f.sigma_position_m,
                                                                 f.sigma_rotation_rad)),
                            loss, tag);
}

// Wheel odometry between frames i and i + 1 (null when either lacks it).
ceres::CostFunction* MakeOdometryCost(const CalibrationProblem& p, const BundleOptions& o,
                                      size_t i) {
  const Frame &a = p.frames[i], &b = p.frames[i + 1];
  if (!a.has_odometry || !b.has_odometry) return nullptr;
  const SE2d d = a.odometry.inverse() * b.odometry;
  const double dist = std::hypot(d.x, d.y);
  const double sxy = std::max(o.odometry_sigma_min_m, o.odometry_sigma_fraction * dist);
  const double sth = std::max(o.odometry_sigma_min_rad, o.odometry_sigma_rad_per_m * dist);
  return new ceres::AutoDiffCostFunction<internal::OdometryFactor, 3, 6, 6>(
      new internal::OdometryFactor(d, sxy, sth));
}

ceres::CostFunction* MakePlanarCost(const BundleOptions& o) {
  return new ceres::AutoDiffCostFunction<internal::PlanarMotionPrior, 3, 6, 1>(
      new internal::PlanarMotionPrior(o.planar_sigma_height_m / o.planar_weight,
                                      o.planar_sigma_tilt_rad / o.planar_weight));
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
    tag_observed_.assign(p.fiducials.size(), false);
    std::vector<bool>& tag_observed = tag_observed_;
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
      used_.push_back(static_cast<int>(&ob - p.observations.data()));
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
        ceres::CostFunction* c = MakeOdometryCost(p, o, i);
        if (c == nullptr) continue;
        problem_.AddResidualBlock(c, nullptr, s->poses[i].data(), s->poses[i + 1].data());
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
        problem_.AddResidualBlock(MakePlanarCost(o), nullptr, pose, &s->height);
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
        AddFiducialPrior(&problem_, f, o, tag);
      } else {
        problem_.SetParameterBlockConstant(tag);
      }
    }
  }

  ceres::Problem& problem() { return problem_; }
  const std::vector<int>& free_frames() const { return free_frames_; }
  // Observations with a residual (those projecting at the start), by index.
  const std::vector<int>& used_observations() const { return used_; }
  const std::vector<bool>& tag_observed() const { return tag_observed_; }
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
  std::vector<int> used_;
  std::vector<bool> tag_observed_;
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

constexpr int kFirstPoseStepIterations = 10;

ceres::Solver::Options StepSolveOptions(const BundleOptions& o, ceres::LinearSolverType type) {
  ceres::Solver::Options so;
  so.linear_solver_type = type;
  so.max_num_iterations = o.max_iterations;
  so.function_tolerance = o.function_tolerance;
  so.num_threads = o.num_threads;
  so.logging_type = ceres::SILENT;
  return so;
}

// The paper's alternation over a State: a pose step (every pose, the tags held) and a fiducial
// step (the tags with the chosen subset of the poses). The two half-step problems are built once
// and read the State's blocks at each solve. Not thread-safe.
class Alternation {
 public:
  Alternation(const CalibrationProblem& p, const internal::PointProjector& cam,
              const BundleOptions& o, const std::vector<int>& used, State* s)
      : p_(p), cam_(cam), o_(o), used_(used), s_(s) {
    BuildPoseStep();
  }

  // Tags held, the poses form a chain (odometry): a banded system, sparse Cholesky.
  void PoseStep(int max_iterations) {
    ceres::Solver::Options so = StepSolveOptions(o_, ceres::SPARSE_NORMAL_CHOLESKY);
    so.max_num_iterations = std::min(so.max_num_iterations, max_iterations);
    ceres::Solver::Summary cs;
    ceres::Solve(so, &pose_problem_, &cs);
  }

  // Chooses the frames of the fiducial step (from the current poses) and builds its problem.
  void ChooseFiducialFrames() {
    selected_ = SelectForConditioning();
    BuildFiducialStep();
  }
  int selected_count() const {
    return static_cast<int>(std::count(selected_.begin(), selected_.end(), true));
  }

  // The subset's poses are independent given the tags (no odometry between them): eliminated
  // by the Schur complement, leaving the tags' small dense system.
  void FiducialStep() {
    if (!o_.fit_fiducials) return;
    ceres::Solver::Summary cs;
    ceres::Solve(StepSolveOptions(o_, ceres::DENSE_SCHUR), &fiducial_problem_, &cs);
  }

 private:
  void AddReprojection(ceres::Problem* prob, const Observation& ob) {
    const FiducialPrior& f = p_.fiducials[static_cast<size_t>(ob.fiducial)];
    prob->AddResidualBlock(new ceres::AutoDiffCostFunction<internal::BundleReprojection, 2, 6, 6>(
                               new internal::BundleReprojection(
                                   &cam_, CornerInTag(ob.corner, f.size), ob.pixel, ob.sigma_px)),
                           MakeLoss(o_), s_->poses[static_cast<size_t>(ob.frame)].data(),
                           s_->tags[static_cast<size_t>(ob.fiducial)].data());
  }

  // Every frame from the tags it sees, linked to its neighbours by the odometry and to the
  // shared height by the planar prior; the tags held.
  void BuildPoseStep() {
    const size_t nf = p_.frames.size();
    std::vector<bool> in(nf, false);
    for (int k : used_) {
      const Observation& ob = p_.observations[static_cast<size_t>(k)];
      AddReprojection(&pose_problem_, ob);
      in[static_cast<size_t>(ob.frame)] = true;
    }
    for (Params& t : s_->tags) {
      if (pose_problem_.HasParameterBlock(t.data()))
        pose_problem_.SetParameterBlockConstant(t.data());
    }
    if (o_.use_odometry) {
      for (size_t i = 0; i + 1 < nf; ++i) {
        ceres::CostFunction* c = MakeOdometryCost(p_, o_, i);
        if (c == nullptr) continue;
        pose_problem_.AddResidualBlock(c, nullptr, s_->poses[i].data(), s_->poses[i + 1].data());
        in[i] = in[i + 1] = true;
      }
    }
    for (size_t i = 0; i < nf; ++i) {
      if (in[i] && o_.planar_weight > 0) {
        pose_problem_.AddResidualBlock(MakePlanarCost(o_), nullptr, s_->poses[i].data(),
                                       &s_->height);
      }
    }
    if (o_.gauge == Gauge::kFirstPose && pose_problem_.HasParameterBlock(s_->poses[0].data())) {
      pose_problem_.SetParameterBlockConstant(s_->poses[0].data());
    }
  }

  // The tags from the chosen subset of the poses: each tag from the chosen frames that see it
  // (from all that see it, those held, when fewer than two chosen ones do), with its prior.
  // The subset's poses move with the tags (with the planar prior): a tag and the poses that see
  // it shift together along directions the images cannot tell apart, and with the poses held
  // that coupled mode would close only at the priors' weight per round. The other poses are
  // not part of this step; the pose step then follows the tags.
  void BuildFiducialStep() {
    const size_t nt = p_.fiducials.size();
    std::vector<std::vector<int>> chosen(nt), all(nt);
    std::vector<std::vector<int>> frames_chosen(nt);
    for (int k : used_) {
      const Observation& ob = p_.observations[static_cast<size_t>(k)];
      const size_t j = static_cast<size_t>(ob.fiducial);
      all[j].push_back(k);
      if (!selected_[static_cast<size_t>(ob.frame)]) continue;
      chosen[j].push_back(k);
      if (frames_chosen[j].empty() || frames_chosen[j].back() != ob.frame) {
        frames_chosen[j].push_back(ob.frame);
      }
    }
    for (size_t j = 0; j < nt; ++j) {
      if (all[j].empty()) continue;
      for (int k : frames_chosen[j].size() >= 2 ? chosen[j] : all[j]) {
        AddReprojection(&fiducial_problem_, p_.observations[static_cast<size_t>(k)]);
      }
      const FiducialPrior& f = p_.fiducials[j];
      AddFiducialPrior(&fiducial_problem_, f, o_, s_->tags[j].data());
    }
    for (size_t i = 0; i < s_->poses.size(); ++i) {
      double* x = s_->poses[i].data();
      if (!fiducial_problem_.HasParameterBlock(x)) continue;
      const bool held = !selected_[i] || (i == 0 && o_.gauge == Gauge::kFirstPose);
      if (held) {
        fiducial_problem_.SetParameterBlockConstant(x);
      } else if (o_.planar_weight > 0) {
        fiducial_problem_.AddResidualBlock(MakePlanarCost(o_), nullptr, x, &s_->height);
      }
    }
  }

  // About `alternation_pose_fraction` of the observing frames, chosen so that each tag is seen
  // from across its range of viewing directions and distances and across the run: each tag's
  // observers are binned by azimuth in the tag frame (6 bins over the half space in front),
  // distance (3 bins, log-spaced over that tag's range) and time (4 quarters of the run); the
  // tags take turns, each taking a frame from its least-covered non-empty bin, so that a tag's
  // position is fixed by rays that cross at wide angles rather than by a run of nearly parallel
  // ones (what a stride through the run gives a tag that is seen mostly from one aisle).
  std::vector<bool> SelectForConditioning() const {
    constexpr int kAz = 6, kDist = 3, kTime = 4, kCells = kAz * kDist * kTime;
    constexpr int kMinFramesPerTag = 12;
    const size_t nf = p_.frames.size(), nt = p_.fiducials.size();
    std::vector<std::vector<int>> seen_by(nt);  // frames per tag
    std::vector<int> tags_in_frame(nf, 0);
    for (int k : used_) {
      const Observation& ob = p_.observations[static_cast<size_t>(k)];
      std::vector<int>& v = seen_by[static_cast<size_t>(ob.fiducial)];
      if (v.empty() || v.back() != ob.frame) {
        v.push_back(ob.frame);
        ++tags_in_frame[static_cast<size_t>(ob.frame)];
      }
    }
    int observing = 0;
    for (int c : tags_in_frame) observing += c > 0;
    const int budget =
        std::max(1, static_cast<int>(std::ceil(o_.alternation_pose_fraction * observing)));
    // Per tag: its frames grouped by cell.
    std::vector<std::vector<std::vector<int>>> cells(nt, std::vector<std::vector<int>>(kCells));
    std::vector<std::vector<std::pair<int, int>>> cells_of_frame(nf);  // (tag, cell)
    for (size_t j = 0; j < nt; ++j) {
      if (seen_by[j].empty()) continue;
      const SE3d tag_inv = internal::ParamsToPose(s_->tags[j].data()).inverse();
      std::vector<double> az, dist;
      for (int f : seen_by[j]) {
        const Vec3d v = tag_inv * Vec3d(s_->poses[static_cast<size_t>(f)][3],
                                        s_->poses[static_cast<size_t>(f)][4],
                                        s_->poses[static_cast<size_t>(f)][5]);
        az.push_back(std::atan2(v.x(), v.z()));
        dist.push_back(std::max(v.norm(), 1e-3));
      }
      const double lo = std::log(*std::min_element(dist.begin(), dist.end()));
      const double hi = std::log(*std::max_element(dist.begin(), dist.end()));
      for (size_t m = 0; m < seen_by[j].size(); ++m) {
        const int f = seen_by[j][m];
        const int a = std::clamp(static_cast<int>((az[m] + M_PI_2) / M_PI * kAz), 0, kAz - 1);
        const int d =
            hi > lo ? std::clamp(static_cast<int>((std::log(dist[m]) - lo) / (hi - lo) * kDist), 0,
                                 kDist - 1)
                    : 0;
        const int t =
            std::clamp(static_cast<int>(static_cast<double>(f) * kTime / static_cast<double>(nf)),
                       0, kTime - 1);
        const int c = a + kAz * (d + kDist * t);
        cells[j][static_cast<size_t>(c)].push_back(f);
        cells_of_frame[static_cast<size_t>(f)].push_back({static_cast<int>(j), c});
      }
    }
    std::vector<bool> selected(nf, false);
    std::vector<std::vector<int>> covered(nt, std::vector<int>(kCells, 0));
    std::vector<std::vector<size_t>> next(nt, std::vector<size_t>(kCells, 0));
    std::vector<int> chosen(nt, 0);  // chosen frames that see each tag
    int count = 0;
    auto take = [&](int f) {
      selected[static_cast<size_t>(f)] = true;
      ++count;
      for (const auto& [j, c] : cells_of_frame[static_cast<size_t>(f)]) {
        ++covered[static_cast<size_t>(j)][static_cast<size_t>(c)];
        ++chosen[static_cast<size_t>(j)];
      }
    };
    // Takes one more frame for tag j; false when every frame that sees it is taken.
    auto take_for = [&](size_t j) {
      // The least-covered cell that still has an unchosen frame (ties: the fuller cell).
      int best = -1;
      for (int c = 0; c < kCells; ++c) {
        const std::vector<int>& v = cells[j][static_cast<size_t>(c)];
        size_t& k = next[j][static_cast<size_t>(c)];
        while (k < v.size() && selected[static_cast<size_t>(v[k])]) ++k;
        if (k >= v.size()) continue;
        if (best < 0 ||
            covered[j][static_cast<size_t>(c)] < covered[j][static_cast<size_t>(best)] ||
            (covered[j][static_cast<size_t>(c)] == covered[j][static_cast<size_t>(best)] &&
             v.size() > cells[j][static_cast<size_t>(best)].size())) {
          best = c;
        }
      }
      if (best < 0) return false;
      // Within the cell: the middle one in time first, then a prime stride through the rest.
      const std::vector<int>& v = cells[j][static_cast<size_t>(best)];
      int pick = v[next[j][static_cast<size_t>(best)]];
      for (size_t r = 0, n = v.size(); r < n; ++r) {
        const size_t idx = (n / 2 + r * 7919) % n;
        if (!selected[static_cast<size_t>(v[idx])]) {
          pick = v[idx];
          break;
        }
      }
      take(pick);
      return true;
    };
    for (bool progress = true; progress && count < budget;) {
      progress = false;
      for (size_t j = 0; j < nt && count < budget; ++j) progress = take_for(j) || progress;
    }
    // A tag seen from few places gets few frames of an even share: each keeps at least
    // kMinFramesPerTag (or all its frames), a small excess over the fraction.
    for (size_t j = 0; j < nt; ++j) {
      while (chosen[j] < kMinFramesPerTag && take_for(j)) {
      }
    }
    return selected;
  }

  const CalibrationProblem& p_;
  const internal::PointProjector& cam_;
  const BundleOptions& o_;
  const std::vector<int>& used_;
  State* s_;
  ceres::Problem pose_problem_, fiducial_problem_;
  std::vector<bool> selected_;
};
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

Result<BundleStrategy> ParseBundleStrategy(const std::string& name) {
  if (name == "joint") return BundleStrategy::kJoint;
  if (name == "alternation") return BundleStrategy::kAlternation;
  return InvalidArgument("expected joint or alternation, got " + name);
}

Result<LinearSolver> ParseLinearSolver(const std::string& name) {
  for (LinearSolver s : {LinearSolver::kAuto, LinearSolver::kDenseSchur, LinearSolver::kSparseSchur,
                         LinearSolver::kIterativeSchur}) {
    if (name == LinearSolverName(s)) return s;
  }
  return InvalidArgument("expected auto, dense_schur, sparse_schur or iterative_schur, got " +
                         name);
}

Result<RobustLoss> ParseRobustLoss(const std::string& name) {
  if (name == "none") return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  return InvalidArgument("expected none, huber or cauchy, got " + name);
}

Status BundleOptions::Validate() const {
  auto fail = [](std::string m) { return InvalidArgument(std::move(m)); };
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (dense_schur_max_frames < 0 || sparse_schur_max_frames < dense_schur_max_frames) {
    return fail("dense_schur_max_frames, sparse_schur_max_frames: expected 0 <= dense <= sparse");
  }
  if (loss != RobustLoss::kNone && !positive(loss_scale)) {
    return fail("loss_scale: expected a positive scale (in detection sigmas)");
  }
  if (prior_loss != RobustLoss::kNone && !positive(prior_loss_scale)) {
    return fail("prior_loss_scale: expected a positive scale (in survey sigmas)");
  }
  if (!positive(prior_outlier_sigma)) {
    return fail("prior_outlier_sigma: expected a positive threshold (in survey sigmas)");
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
    if (alternation_rounds < 1)
      return fail("alternation_rounds: expected at least 1 (the most rounds)");
    if (!(alternation_pose_fraction > 0 && alternation_pose_fraction <= 1)) {
      return fail("alternation_pose_fraction: expected a fraction in (0, 1]");
    }
    if (!(alternation_cost_tolerance >= 0) || !std::isfinite(alternation_cost_tolerance) ||
        !(alternation_change_tolerance_m >= 0) || !std::isfinite(alternation_change_tolerance_m)) {
      return fail(
          "alternation_cost_tolerance, alternation_change_tolerance_m: expected finite values "
          ">= 0");
    }
  }
  if (covariance_frames < -1) return fail("covariance_frames: expected -1 (all), 0 or a count");
  return Status::Ok();
}

std::string BundleSummary::BriefReport() const {
  return fmt::format(
             "bundle ({}, {}): {} frames, {} fiducials, {} corners ({} dropped, {} rejected); cost "
             "{:.6g} -> {:.6g}, RMS {:.3f} -> {:.3f} px, {} iterations, {:.2f} s; {}{}",
             BundleStrategyName(strategy), linear_solver, frames, fiducials, observations,
             observations_dropped, rejected.total(), initial_cost, final_cost, initial_rms_px,
             rms_px, iterations, time_s, message,
             covariance_ok || covariances.empty() ? "" : "; covariance: " + covariance_message) +
         PriorOutlierReport();
}

std::string BundleSummary::PriorOutlierReport() const {
  if (prior_outliers.empty()) return "";
  std::string out =
      fmt::format("; {} fiducial(s) disagree with the survey:", prior_outliers.size());
  for (const PriorOutlier& q : prior_outliers) {
    out +=
        fmt::format(" {} {} ({:.1f} cm, {:.1f} sigma)", q.family, q.id, 100 * q.moved_m, q.sigmas);
  }
  return out;
}

BundleResult BundleAdjust(const CalibrationProblem& p, const BundleOptions& o) {
  if (const Status s = o.Validate(); !s.ok())
    throw std::invalid_argument("BundleOptions: " + s.message());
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
    sum.linear_solver = "SPARSE_NORMAL_CHOLESKY per half step";
    Alternation alt(p, cam, o, joint.used_observations(), &s);
    std::vector<SE3d> poses_out, tags_out;
    auto finish_round = [&](int round, const State& before) {
      AlternationRound r;
      r.round = round;
      r.time_s = Seconds(start);
      r.cost = joint.Cost();
      for (size_t i = 0; i < s.poses.size(); ++i) {
        r.max_pose_change_m =
            std::max(r.max_pose_change_m, (Eigen::Map<const Vec3d>(s.poses[i].data() + 3) -
                                           Eigen::Map<const Vec3d>(before.poses[i].data() + 3))
                                              .norm());
      }
      for (size_t j = 0; j < s.tags.size(); ++j) {
        r.max_fiducial_change_m =
            std::max(r.max_fiducial_change_m, (Eigen::Map<const Vec3d>(s.tags[j].data() + 3) -
                                               Eigen::Map<const Vec3d>(before.tags[j].data() + 3))
                                                  .norm());
      }
      sum.rounds.push_back(r);
      if (o.on_round) {
        poses_out.resize(s.poses.size());
        tags_out.resize(s.tags.size());
        for (size_t i = 0; i < s.poses.size(); ++i)
          poses_out[i] = internal::ParamsToPose(s.poses[i].data());
        for (size_t j = 0; j < s.tags.size(); ++j)
          tags_out[j] = internal::ParamsToPose(s.tags[j].data());
        o.on_round(r, poses_out, tags_out);
      }
    };
    auto sample = [&](const char* stage, int round) {
      sum.cost_history.push_back({stage, round, Seconds(start), joint.Cost()});
      if (o.on_iteration) o.on_iteration(sum.cost_history.back());
      ++sum.iterations;
    };
    State before = s;
    // The first pose step fits the poses to tags still at their priors (centimetres off, so
    // the odometry and the corners disagree and it converges slowly); it only has to be close
    // enough to choose the subset and start the fiducial step, which fixes the tags.
    alt.PoseStep(kFirstPoseStepIterations);
    sample("poses", 0);
    finish_round(0, before);
    // Chosen from the first poses, which are already close (the tags start at their priors).
    alt.ChooseFiducialFrames();
    sum.fiducial_step_frames = alt.selected_count();
    bool converged = false;
    int round = 1;
    for (; round <= o.alternation_rounds && !converged; ++round) {
      before = s;
      const double cost_before = sum.rounds.back().cost;
      alt.FiducialStep();
      sample("fiducials", round);
      alt.PoseStep(o.max_iterations);
      sample("poses", round);
      finish_round(round, before);
      const AlternationRound& r = sum.rounds.back();
      converged = (cost_before - r.cost) <= o.alternation_cost_tolerance * r.cost &&
                  r.max_pose_change_m <= o.alternation_change_tolerance_m;
    }
    sum.usable = true;
    sum.converged = converged;
    sum.message = converged
                      ? fmt::format(
                            "converged after {} rounds (cost change <= {:g} of the cost, no camera "
                            "moved more than {:g} m in the last round); {} frames in the fiducial "
                            "step",
                            round - 1, o.alternation_cost_tolerance,
                            o.alternation_change_tolerance_m, sum.fiducial_step_frames)
                      : fmt::format(
                            "stopped at the round limit ({}) before converging; {} frames in the "
                            "fiducial step",
                            o.alternation_rounds, sum.fiducial_step_frames);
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
    blocks.reserve(cov_frames.size());
    for (int f : cov_frames) {
      blocks.emplace_back(s.poses[static_cast<size_t>(f)].data(),
                          s.poses[static_cast<size_t>(f)].data());
    }
    // The fitted tags too (what the error model's fiducial bound is taken from); the
    // factorisation is shared, so they cost little more.
    std::vector<int> cov_tags;
    for (size_t j = 0; o.fit_fiducials && j < p.fiducials.size(); ++j) {
      if (!joint.tag_observed()[j]) continue;
      cov_tags.push_back(static_cast<int>(j));
      blocks.emplace_back(s.tags[j].data(), s.tags[j].data());
    }
    if (covariance.Compute(blocks, &joint.problem())) {
      sum.covariance_ok = true;
      for (int j : cov_tags) {
        const double* tag = s.tags[static_cast<size_t>(j)].data();
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
        covariance.GetCovarianceBlock(tag, tag, c.data());
        FiducialCovariance fc;
        fc.fiducial = j;
        fc.position = c.block<3, 3>(3, 3);  // the translation is the world position
        if (fc.position.allFinite()) sum.fiducial_covariances.push_back(fc);
      }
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
    // The images moved the tag further from its surveyed place than the survey's sigma allows:
    // the survey is wrong there (a tag never seen stays at its prior and is never flagged).
    const FiducialPrior& f = p.fiducials[j];
    const double moved_m = (result.fiducials[j].translation() - f.T_world_tag.translation()).norm();
    const double sigmas = moved_m / f.sigma_position_m;
    if (o.fit_fiducials && sigmas > o.prior_outlier_sigma)
      sum.prior_outliers.push_back({static_cast<int>(j), f.family, f.id, moved_m, sigmas});
  }
  result.camera_height_m = s.height;
  return result;
}

}  // namespace soi::calib
