// Simulated fiducial survey (survey.hpp).
#include "soi/hw_sim/world/survey.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace soi::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

}  // namespace

Status SurveyOptions::Validate() const {
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!finite_nonneg(sigma_position_m) || !finite_nonneg(sigma_normal_deg)) {
    return InvalidArgument(
        fmt::format("survey: sigma_position_m {} and sigma_normal_deg {} must be finite and >= 0",
                    sigma_position_m, sigma_normal_deg));
  }
  if (!(blunder_fraction >= 0 && blunder_fraction <= 1)) {
    return InvalidArgument(
        fmt::format("survey: blunder_fraction {} must be in [0, 1]", blunder_fraction));
  }
  if (!finite_nonneg(blunder_min_m) || !(blunder_max_m >= blunder_min_m) ||
      !std::isfinite(blunder_max_m)) {
    return InvalidArgument(
        fmt::format("survey: blunder range [{}, {}] m must be finite with 0 <= min <= max",
                    blunder_min_m, blunder_max_m));
  }
  return Status::Ok();
}

Result<SimulatedSurvey> SurveyScene(const scene::Scene& scene, const SurveyOptions& o) {
  SOI_RETURN_IF_ERROR(o.Validate());
  const std::size_t n = scene.fiducials.size();
  if (n == 0) return InvalidArgument("survey: scene '" + scene.name + "' has no fiducials");
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  // Which tags are mis-recorded: ceil(fraction * n), drawn without replacement.
  const auto blunders =
      static_cast<std::size_t>(std::ceil(o.blunder_fraction * static_cast<double>(n) - 1e-9));
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<bool> blunder(n, false);
  for (std::size_t k = 0; k < std::min(blunders, n); ++k) blunder[order[k]] = true;

  SimulatedSurvey out;
  out.survey.name = scene.name + " (simulated survey)";
  out.survey.scene = scene.name;
  // The file states what the surveyor believes of the tape: the sigma, not the blunders.
  out.survey.sigma_position_m = o.sigma_position_m > 0 ? o.sigma_position_m : 1e-4;
  out.survey.sigma_normal_deg = o.sigma_normal_deg > 0 ? o.sigma_normal_deg : 0.01;
  for (std::size_t i = 0; i < n; ++i) {
    const scene::Fiducial& truth = scene.fiducials[i];
    const geom::Vec3d t = truth.pose.translation();
    const geom::Vec3d x_axis = truth.pose.rotate(geom::Vec3d::UnitX());
    const geom::Vec3d y_axis = truth.pose.rotate(geom::Vec3d::UnitY());
    geom::Vec3d p = t + o.sigma_position_m * geom::Vec3d(gauss(rng), gauss(rng), gauss(rng));
    if (blunder[i]) {
      // A misread tape: the whole offset lies in the wall's plane.
      const double a = 2 * M_PI * uniform(rng);
      const double d = o.blunder_min_m + (o.blunder_max_m - o.blunder_min_m) * uniform(rng);
      p += d * (std::cos(a) * x_axis + std::sin(a) * y_axis);
    }
    const double s = o.sigma_normal_deg * kDeg;
    const geom::Vec3d tilt = s * gauss(rng) * x_axis + s * gauss(rng) * y_axis;
    const geom::SE3d tilted(geom::SE3d::ExpSO3(tilt) * truth.pose.rotation(), p);
    scene::Fiducial f = truth;
    // An upright tag is written by its normal, so it is read back upright about the new normal.
    const bool upright = scene::TagPoseFromNormal(t, truth.normal())
                             .rotation()
                             .angularDistance(truth.pose.rotation()) < 1e-6;
    f.pose = upright ? scene::TagPoseFromNormal(p, tilted.rotate(geom::Vec3d::UnitZ())) : tilted;

    fiducial::SurveyedFiducial sf;
    sf.tag = f;
    sf.sigma_position_m = out.survey.sigma_position_m;
    sf.sigma_rotation_rad = out.survey.sigma_normal_deg * kDeg;
    out.survey.fiducials.push_back(sf);

    SurveyError e;
    e.family = truth.family;
    e.id = truth.id;
    e.position_error_m = (p - t).norm();
    e.normal_error_deg = std::acos(std::clamp(f.normal().dot(truth.normal()), -1.0, 1.0)) / kDeg;
    e.blunder = blunder[i];
    out.errors.push_back(e);
  }
  return out;
}

}  // namespace soi::sim
