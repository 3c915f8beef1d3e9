#include "soi/host/calibration/intrinsics.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "residuals.hpp"
#include "soi/common/camera/mei.hpp"
#include "soi/common/camera/paraboloid.hpp"
#include "soi/common/camera/paraboloid_nontelecentric.hpp"
#include "solver_history.hpp"

namespace soi::calib {

namespace {

using Clock = internal::SolveClock;
using camera::MeiModel;
using camera::ParaboloidModel;
using camera::ParaboloidNonTelecentricModel;
using internal::HistoryCallback;
using internal::Seconds;
using NT = ParaboloidNonTelecentricModel;

double Param(const camera::CameraSpec& spec, const char* name, double fallback) {
  const auto it = spec.parameters.find(name);
  return it == spec.parameters.end() ? fallback : it->second;
}

template <class Model>
camera::CameraSpec SpecOf(const std::array<double, Model::kNumParams>& k, int width, int height) {
  camera::CameraSpec spec;
  spec.model = Model::kName;
  spec.width = width;
  spec.height = height;
  for (int i = 0; i < Model::kNumParams; ++i) spec.parameters[Model::kParamNames[i]] = k[i];
  return spec;
}

template <class Model>
ModelFit FitModel(const CalibrationProblem& problem, std::array<double, Model::kNumParams> k,
                  const std::vector<SE3d>& poses0, const std::vector<int>& fixed,
                  const IntrinsicsOptions& options, Clock::time_point start) {
  constexpr int kN = Model::kNumParams;
  const auto t0 = Clock::now();
  ModelFit fit;
  fit.model = Model::kName;
  std::vector<std::array<double, 6>> poses(poses0.size());
  for (size_t i = 0; i < poses0.size(); ++i) internal::PoseToParams(poses0[i], poses[i].data());

  ceres::Problem cp;
  cp.AddParameterBlock(k.data(), kN);
  if (!fixed.empty()) cp.SetManifold(k.data(), new ceres::SubsetManifold(kN, fixed));
  std::vector<std::array<double, 6>> tags(problem.fiducials.size());
  for (size_t j = 0; j < tags.size(); ++j)
    internal::PoseToParams(problem.fiducials[j].T_world_tag, tags[j].data());
  std::vector<double> sigmas;
  std::vector<bool> frame_used(poses.size(), false), tag_used(tags.size(), false);
  for (const Observation& o : problem.observations) {
    const auto fi = static_cast<size_t>(o.fiducial);
    double* pose = poses[static_cast<size_t>(o.frame)].data();
    double r[2];
    if (options.free_fiducials) {
      internal::IntrinsicTagReprojection<Model> f(CornerInTag(o.corner, problem.fiducials[fi].size),
                                                  o.pixel, o.sigma_px);
      if (!f(k.data(), pose, tags[fi].data(), r) || !std::isfinite(r[0] + r[1])) {
        ++fit.observations_dropped;
        continue;
      }
      cp.AddResidualBlock(
          new ceres::AutoDiffCostFunction<internal::IntrinsicTagReprojection<Model>, 2, kN, 6, 6>(
              new internal::IntrinsicTagReprojection<Model>(f)),
          nullptr, k.data(), pose, tags[fi].data());
      tag_used[fi] = true;
    } else {
      internal::IntrinsicReprojection<Model> f(problem.fiducials[fi].Corner(o.corner), o.pixel,
                                               o.sigma_px);
      if (!f(k.data(), pose, r) || !std::isfinite(r[0] + r[1])) {
        ++fit.observations_dropped;
        continue;
      }
      cp.AddResidualBlock(
          new ceres::AutoDiffCostFunction<internal::IntrinsicReprojection<Model>, 2, kN, 6>(
              new internal::IntrinsicReprojection<Model>(f)),
          nullptr, k.data(), pose);
    }
    sigmas.push_back(o.sigma_px);
    frame_used[static_cast<size_t>(o.frame)] = true;
  }
  fit.observations_used = static_cast<int>(sigmas.size());
  // The survey as a prior on each tag seen, robust: a misread tape measure gives way to the
  // images instead of pulling the camera model toward it.
  int n_tags = 0;
  for (size_t j = 0; j < tags.size(); ++j) {
    if (!tag_used[j]) continue;
    const FiducialPrior& f = problem.fiducials[j];
    cp.AddResidualBlock(
        new ceres::AutoDiffCostFunction<internal::FiducialPoseFactor, 6, 6>(
            new internal::FiducialPoseFactor(f.T_world_tag, f.sigma_position_m,
                                             f.sigma_rotation_rad)),
        options.prior_loss_scale > 0 ? new ceres::CauchyLoss(options.prior_loss_scale) : nullptr,
        tags[j].data());
    ++n_tags;
  }
  // The cart rolls on a flat floor with the mirror axis vertical: without this prior a shift of
  // the principal point trades against tilting every pose when the tags span few elevations.
  double height = 0;
  int n_prior = 0;
  if (options.planar_weight > 0) {
    int n = 0;
    for (size_t i = 0; i < poses.size(); ++i) {
      if (!frame_used[i]) continue;
      height += poses[i][5];
      ++n;
    }
    height /= std::max(1, n);
    for (size_t i = 0; i < poses.size(); ++i) {
      if (!frame_used[i]) continue;
      cp.AddResidualBlock(new ceres::AutoDiffCostFunction<internal::PlanarMotionPrior, 3, 6, 1>(
                              new internal::PlanarMotionPrior(
                                  options.planar_sigma_height_m / options.planar_weight,
                                  options.planar_sigma_tilt_rad / options.planar_weight)),
                          nullptr, poses[i].data(), &height);
      n_prior += 3;
    }
  }
  // Each tag's 6 prior residuals pay for its 6 unknowns.
  const int n_free = kN - static_cast<int>(fixed.size()) +
                     6 * static_cast<int>(std::count(frame_used.begin(), frame_used.end(), true)) +
                     6 * n_tags + (n_prior > 0 ? 1 : 0);
  const int n_res = 2 * fit.observations_used + n_prior + 6 * n_tags;
  if (fit.observations_used == 0 || n_res <= n_free) {
    fit.message = fmt::format("{}: {} corners in the field of view for {} unknowns: too few",
                              Model::kName, fit.observations_used, n_free);
    fit.spec = SpecOf<Model>(k, problem.camera.width, problem.camera.height);
    fit.poses = poses0;
    return fit;
  }

  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (size_t i = 0; i < poses.size(); ++i) {
    if (frame_used[i]) ordering->AddElementToGroup(poses[i].data(), 0);
  }
  ordering->AddElementToGroup(k.data(), 1);
  if (n_prior > 0) ordering->AddElementToGroup(&height, 1);
  for (size_t j = 0; j < tags.size(); ++j) {
    if (tag_used[j]) ordering->AddElementToGroup(tags[j].data(), 1);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.linear_solver_ordering = ordering;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = 1e-14;
  so.num_threads = options.num_threads;
  HistoryCallback history(Model::kName, start, &fit.cost_history, &options.on_iteration);
  so.callbacks.push_back(&history);
  // Per-axis RMS at the start, from the reprojection residuals (they come first).
  {
    std::vector<double> r0;
    cp.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, &r0, nullptr, nullptr);
    double s2 = 0;
    for (size_t i = 0; i < sigmas.size(); ++i) {
      s2 += (r0[2 * i] * r0[2 * i] + r0[2 * i + 1] * r0[2 * i + 1]) * sigmas[i] * sigmas[i];
    }
    fit.initial_rms_px = std::sqrt(s2 / (2.0 * static_cast<double>(sigmas.size())));
  }
  ceres::Solver::Summary summary;
  ceres::Solve(so, &cp, &summary);

  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.message = summary.message;
  fit.iterations = static_cast<int>(summary.iterations.size()) - 1;
  std::vector<double> residuals;
  double cost = 0;
  cp.Evaluate(ceres::Problem::EvaluateOptions(), &cost, &residuals, nullptr, nullptr);
  double sum2 = 0;
  fit.residuals_px.reserve(sigmas.size());
  for (size_t i = 0; i < sigmas.size(); ++i) {
    const double ex = residuals[2 * i] * sigmas[i], ey = residuals[2 * i + 1] * sigmas[i];
    sum2 += ex * ex + ey * ey;
    fit.residuals_px.push_back(std::hypot(ex, ey));
  }
  fit.rms_px = std::sqrt(sum2 / (2.0 * static_cast<double>(sigmas.size())));
  fit.variance_factor = 2.0 * summary.final_cost / static_cast<double>(n_res - n_free);

  std::array<double, static_cast<std::size_t>(kN) * kN> cov{};
  if (options.compute_covariance && summary.IsSolutionUsable()) {
    ceres::Covariance::Options co;
    co.num_threads = options.num_threads;
    co.algorithm_type = ceres::SPARSE_QR;
    ceres::Covariance covariance(co);
    const std::vector<std::pair<const double*, const double*>> blocks = {{k.data(), k.data()}};
    if (covariance.Compute(blocks, &cp) &&
        covariance.GetCovarianceBlock(k.data(), k.data(), cov.data())) {
      fit.covariance_ok = true;
    } else {
      fit.covariance_message =
          "the Jacobian is rank deficient: some parameters are not determined by these views";
    }
  }
  const double scale = options.scale_covariance_by_fit ? std::max(fit.variance_factor, 1e-300) : 1;
  for (int i = 0; i < kN; ++i) {
    FittedParameter p;
    p.name = Model::kParamNames[i];
    p.value = k[i];
    p.fitted = std::find(fixed.begin(), fixed.end(), i) == fixed.end();
    if (p.fitted && fit.covariance_ok) p.sigma = std::sqrt(std::max(0.0, cov[i * kN + i] * scale));
    fit.parameters.push_back(p);
  }
  fit.spec = SpecOf<Model>(k, problem.camera.width, problem.camera.height);
  fit.poses.resize(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) fit.poses[i] = internal::ParamsToPose(poses[i].data());
  fit.fiducial_poses.resize(tags.size());
  for (size_t j = 0; j < tags.size(); ++j) {
    fit.fiducial_poses[j] = internal::ParamsToPose(tags[j].data());
    if (!tag_used[j]) continue;
    const FiducialPrior& f = problem.fiducials[j];
    const double moved = (fit.fiducial_poses[j].translation() - f.T_world_tag.translation()).norm();
    if (options.free_fiducials && moved > options.prior_outlier_sigma * f.sigma_position_m)
      fit.prior_outliers.push_back({static_cast<int>(j), f.family, f.id, moved});
  }
  fit.time_s = Seconds(t0);
  return fit;
}

std::array<double, ParaboloidModel::kNumParams> IdealStart(const camera::CameraSpec& spec) {
  std::array<double, ParaboloidModel::kNumParams> k{};
  const double w = spec.width, h = spec.height;
  if (spec.model == "mei") {
    k[ParaboloidModel::kFocalRadius] =
        0.5 * (Param(spec, "fx", 0.5 * w) + Param(spec, "fy", 0.5 * w));
  } else {
    k[ParaboloidModel::kFocalRadius] = Param(spec, "focal_radius", 0.5 * std::min(w, h));
  }
  k[ParaboloidModel::kCx] = Param(spec, "cx", 0.5 * (w - 1));
  k[ParaboloidModel::kCy] = Param(spec, "cy", 0.5 * (h - 1));
  k[ParaboloidModel::kMaxFieldAngleDeg] = Param(spec, "max_field_angle_deg", 90.0);
  return k;
}

}  // namespace

Status IntrinsicsOptions::Validate() const {
  auto fail = [](std::string m) { return InvalidArgument(std::move(m)); };
  if (models.empty()) return fail("models: give at least one model");
  for (const std::string& m : models) {
    if (m != ParaboloidModel::kName && m != NT::kName && m != MeiModel::kName) {
      return fail("models: unknown model \"" + m +
                  "\" (expected paraboloid, paraboloid_nontelecentric or mei)");
    }
  }
  if (!(nominal_mirror_h > 0) || !std::isfinite(nominal_mirror_h)) {
    return fail("nominal_mirror_h: expected a positive length in metres");
  }
  if (!(nominal_pinhole_distance > nominal_mirror_h) || !std::isfinite(nominal_pinhole_distance)) {
    return fail("nominal_pinhole_distance: expected a length greater than nominal_mirror_h");
  }
  if (!(planar_weight >= 0) || !std::isfinite(planar_weight)) {
    return fail("planar_weight: expected a finite weight >= 0 (0 turns the prior off)");
  }
  if (!(planar_sigma_height_m > 0) || !(planar_sigma_tilt_rad > 0)) {
    return fail("planar_sigma_height_m, planar_sigma_tilt_rad: expected positive values");
  }
  if (max_iterations < 1) return fail("max_iterations: expected at least 1");
  if (!(function_tolerance > 0) || !(parameter_tolerance > 0)) {
    return fail("function_tolerance, parameter_tolerance: expected positive values");
  }
  if (num_threads < 1) return fail("num_threads: expected at least 1");
  if (!(prior_loss_scale >= 0) || !std::isfinite(prior_loss_scale))
    return fail("prior_loss_scale: expected a scale >= 0 in survey sigmas (0: no robust loss)");
  if (!(prior_outlier_sigma > 0)) return fail("prior_outlier_sigma: expected a positive multiple");
  return Status::Ok();
}

const ModelFit* IntrinsicsResult::Find(const std::string& model) const {
  for (const ModelFit& f : fits) {
    if (f.model == model) return &f;
  }
  return nullptr;
}

std::string IntrinsicsResult::ComparisonTable() const {
  std::string out = fmt::format("{:<27} {:>9} {:>9} {:>6} {:>8} {:>8}\n", "model", "RMS px",
                                "start px", "iters", "time s", "corners");
  for (const ModelFit& f : fits) {
    out += fmt::format("{:<27} {:>9.4f} {:>9.3f} {:>6} {:>8.2f} {:>8}{}\n", f.model, f.rms_px,
                       f.initial_rms_px, f.iterations, f.time_s, f.observations_used,
                       f.converged ? "" : "  (not converged)");
  }
  for (const ModelFit& f : fits) {
    out += fmt::format("{}:{}\n", f.model,
                       f.covariance_ok ? "" : " (no covariance: " + f.covariance_message + ")");
    for (const FittedParameter& p : f.parameters) {
      if (p.fitted) {
        out += fmt::format("  {:<20} {:>14.8g} +- {:.3g}\n", p.name, p.value, p.sigma);
      } else {
        out += fmt::format("  {:<20} {:>14.8g} (fixed)\n", p.name, p.value);
      }
    }
  }
  return out;
}

IntrinsicsResult CalibrateIntrinsics(const CalibrationProblem& problem,
                                     const IntrinsicsOptions& options) {
  if (const Status s = options.Validate(); !s.ok())
    throw std::invalid_argument("IntrinsicsOptions: " + s.message());
  if (problem.frames.empty() || problem.observations.empty()) {
    throw std::invalid_argument(
        "CalibrateIntrinsics: the problem has no frames or no observations");
  }
  if (problem.camera.width <= 0 || problem.camera.height <= 0) {
    throw std::invalid_argument("CalibrateIntrinsics: camera width and height must be positive");
  }
  const auto start = Clock::now();
  IntrinsicsResult result;
  std::vector<SE3d> poses0;
  for (const Frame& f : problem.frames) poses0.push_back(f.T_world_camera);

  const auto wants = [&](const char* m) {
    return std::find(options.models.begin(), options.models.end(), m) != options.models.end();
  };
  const std::array<double, ParaboloidModel::kNumParams> k_ideal0 = IdealStart(problem.camera);
  ModelFit ideal = FitModel<ParaboloidModel>(problem, k_ideal0, poses0,
                                             {ParaboloidModel::kMaxFieldAngleDeg}, options, start);
  // Later models start from the ideal fit when it gave something usable.
  const bool ideal_ok = !ideal.parameters.empty();
  const std::array<double, ParaboloidModel::kNumParams> ki =
      ideal_ok ? std::array<double, ParaboloidModel::kNumParams>{ideal.parameters[0].value,
                                                                 ideal.parameters[1].value,
                                                                 ideal.parameters[2].value,
                                                                 ideal.parameters[3].value}
               : k_ideal0;
  const std::vector<SE3d>& poses1 = ideal_ok ? ideal.poses : poses0;
  if (wants(ParaboloidModel::kName)) result.fits.push_back(ideal);

  if (wants(NT::kName)) {
    std::array<double, NT::kNumParams> k{};
    const bool nt_spec = problem.camera.model == NT::kName;
    k[NT::kFocalRadius] = ki[ParaboloidModel::kFocalRadius];
    k[NT::kAspect] = 1.0;
    k[NT::kMirrorH] = nt_spec ? Param(problem.camera, "mirror_h", options.nominal_mirror_h)
                              : options.nominal_mirror_h;
    k[NT::kPinholeDistance] =
        nt_spec ? Param(problem.camera, "pinhole_distance", options.nominal_pinhole_distance)
                : options.nominal_pinhole_distance;
    for (int i : {NT::kOffsetX, NT::kOffsetY, NT::kOffsetZ}) {
      k[i] = nt_spec ? Param(problem.camera, NT::kParamNames[i], 0.0) : 0.0;
    }
    k[NT::kMaxFieldAngleDeg] = ki[ParaboloidModel::kMaxFieldAngleDeg];
    // A tilted lens moves the mirror's image: at the axis u - cx = F (d / h) tan(tilt_y) and
    // v - cy = -aspect F (d / h) tan(tilt_x). The lens's principal point starts at the image
    // centre (or the spec's), the tilts where they put the ideal fit's centre. Starting from
    // the ideal centre with no tilt instead lands in a distant local minimum along the
    // valley where principal point and tilt trade.
    k[NT::kCx] = nt_spec ? Param(problem.camera, "cx", 0.5 * (problem.camera.width - 1))
                         : 0.5 * (problem.camera.width - 1);
    k[NT::kCy] = nt_spec ? Param(problem.camera, "cy", 0.5 * (problem.camera.height - 1))
                         : 0.5 * (problem.camera.height - 1);
    const double gain = k[NT::kFocalRadius] * k[NT::kPinholeDistance] / k[NT::kMirrorH];
    k[NT::kTiltY] = std::atan((ki[ParaboloidModel::kCx] - k[NT::kCx]) / gain);
    k[NT::kTiltX] = -std::atan((ki[ParaboloidModel::kCy] - k[NT::kCy]) / gain);
    result.fits.push_back(FitModel<NT>(
        problem, k, poses1,
        {NT::kMirrorH, NT::kOffsetX, NT::kOffsetY, NT::kOffsetZ, NT::kMaxFieldAngleDeg}, options,
        start));
  }
  if (wants(MeiModel::kName)) {
    std::array<double, MeiModel::kNumParams> k{};
    k[MeiModel::kFx] = k[MeiModel::kFy] = ki[ParaboloidModel::kFocalRadius];
    k[MeiModel::kCx] = ki[ParaboloidModel::kCx];
    k[MeiModel::kCy] = ki[ParaboloidModel::kCy];
    k[MeiModel::kXi] = 1.0;
    k[MeiModel::kMaxFieldAngleDeg] = ki[ParaboloidModel::kMaxFieldAngleDeg];
    result.fits.push_back(FitModel<MeiModel>(
        problem, k, poses1, {MeiModel::kSkew, MeiModel::kMaxFieldAngleDeg}, options, start));
  }
  return result;
}

}  // namespace soi::calib
