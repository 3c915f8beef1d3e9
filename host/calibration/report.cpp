#include "soi/host/calibration/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>

#include "soi/common/camera/camera_spec_json.hpp"

namespace soi::calib {

namespace {

// The q-quantile (0..1) by rank of the finite values; 0 for none.
double Quantile(const std::vector<double>& values, double q) {
  std::vector<double> v;
  for (double x : values)
    if (std::isfinite(x)) v.push_back(x);
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * (v.size() - 1))));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

constexpr int kW = report::kPlotWidth, kH = report::kPlotHeight, kMargin = report::kPlotMargin;
using report::HtmlEscape;
using report::HtmlPage;

nlohmann::json PoseJson(const SE3d& T) {
  const auto& q = T.rotation();
  const Vec3d& t = T.translation();
  return {{"position", {t.x(), t.y(), t.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

nlohmann::json HistoryJson(const std::vector<CostSample>& h) {
  nlohmann::json out = nlohmann::json::array();
  for (const CostSample& c : h) {
    out.push_back(
        {{"stage", c.stage}, {"iteration", c.iteration}, {"time_s", c.time_s}, {"cost", c.cost}});
  }
  return out;
}

}  // namespace

nlohmann::json IntrinsicsToJson(const IntrinsicsResult& result) {
  nlohmann::json fits = nlohmann::json::array();
  for (const ModelFit& f : result.fits) {
    nlohmann::json params = nlohmann::json::object();
    for (const FittedParameter& p : f.parameters) {
      params[p.name] = {{"value", p.value}, {"fitted", p.fitted}, {"sigma", p.sigma}};
    }
    nlohmann::json poses = nlohmann::json::array();
    for (const SE3d& T : f.poses) poses.push_back(PoseJson(T));
    nlohmann::json outliers = nlohmann::json::array();
    for (const ModelFit::PriorOutlier& o : f.prior_outliers)
      outliers.push_back({{"family", o.family}, {"id", o.id}, {"moved_m", o.moved_m}});
    fits.push_back({{"model", f.model},
                    {"camera_intrinsics", camera::CameraSpecToJson(f.spec)},
                    {"converged", f.converged},
                    {"message", f.message},
                    {"rms_px", f.rms_px},
                    {"initial_rms_px", f.initial_rms_px},
                    {"iterations", f.iterations},
                    {"time_s", f.time_s},
                    {"observations_used", f.observations_used},
                    {"observations_dropped", f.observations_dropped},
                    {"covariance_ok", f.covariance_ok},
                    {"covariance_message", f.covariance_message},
                    {"variance_factor", f.variance_factor},
                    {"parameters", params},
                    {"prior_outliers", outliers},
                    {"poses", poses},
                    {"cost_history", HistoryJson(f.cost_history)}});
  }
  return {{"format", "soi-intrinsics"}, {"format_version", 1}, {"fits", fits}};
}

nlohmann::json BundleToJson(const CalibrationProblem& problem, const BundleResult& result) {
  const BundleSummary& s = result.summary;
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < result.poses.size(); ++i) {
    nlohmann::json f = PoseJson(result.poses[i]);
    f["frame_number"] = i < problem.frames.size() ? problem.frames[i].frame_number : 0;
    frames.push_back(f);
  }
  nlohmann::json tags = nlohmann::json::array();
  for (size_t j = 0; j < result.fiducials.size(); ++j) {
    nlohmann::json t = PoseJson(result.fiducials[j]);
    for (const FiducialCovariance& c : s.fiducial_covariances) {
      if (c.fiducial != static_cast<int>(j)) continue;
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> m = c.position;
      t["position_covariance"] = std::vector<double>(m.data(), m.data() + 9);
    }
    if (j < problem.fiducials.size()) {
      t["family"] = problem.fiducials[j].family;
      t["id"] = problem.fiducials[j].id;
      t["size"] = problem.fiducials[j].size;
    }
    tags.push_back(t);
  }
  nlohmann::json cov = nlohmann::json::array();
  for (const PoseCovariance& c : s.covariances) {
    std::vector<double> m(c.covariance.data(), c.covariance.data() + 36);
    cov.push_back({{"frame", c.frame}, {"covariance", m}});
  }
  // The tags the solve moved well away from their surveyed place: the survey's blunders.
  nlohmann::json prior_outliers = nlohmann::json::array();
  for (const PriorOutlier& q : s.prior_outliers) {
    prior_outliers.push_back(
        {{"family", q.family}, {"id", q.id}, {"moved_m", q.moved_m}, {"sigmas", q.sigmas}});
  }
  nlohmann::json rounds = nlohmann::json::array();
  for (const AlternationRound& r : s.rounds) {
    rounds.push_back({{"round", r.round},
                      {"time_s", r.time_s},
                      {"cost", r.cost},
                      {"max_pose_change_m", r.max_pose_change_m},
                      {"max_fiducial_change_m", r.max_fiducial_change_m}});
  }
  return {{"format", "soi-bundle"},
          {"format_version", 1},
          {"alternation_rounds", rounds},
          {"fiducial_step_frames", s.fiducial_step_frames},
          {"summary",
           {{"strategy", BundleStrategyName(s.strategy)},
            {"linear_solver", s.linear_solver},
            {"usable", s.usable},
            {"converged", s.converged},
            {"message", s.message},
            {"frames", s.frames},
            {"fiducials", s.fiducials},
            {"observations", s.observations},
            {"observations_dropped", s.observations_dropped},
            {"frames_unconstrained", s.frames_unconstrained},
            {"fiducials_unobserved", s.fiducials_unobserved},
            {"rejected_non_finite", s.rejected.non_finite},
            {"rejected_other", s.rejected.total() - s.rejected.non_finite},
            {"initial_cost", s.initial_cost},
            {"final_cost", s.final_cost},
            {"initial_rms_px", s.initial_rms_px},
            {"rms_px", s.rms_px},
            {"residual_px_p99", Quantile(result.residuals_px, 0.99)},
            {"residual_px_p999", Quantile(result.residuals_px, 0.999)},
            {"residual_px_max", Quantile(result.residuals_px, 1.0)},
            {"iterations", s.iterations},
            {"time_s", s.time_s},
            {"covariance_ok", s.covariance_ok},
            {"covariance_frames", s.covariances.size()},
            {"covariance_time_s", s.covariance_time_s},
            {"covariance_message", s.covariance_message},
            {"prior_outliers", prior_outliers}}},
          {"camera_height_m", result.camera_height_m},
          {"frames", frames},
          {"fiducials", tags},
          {"pose_covariances", cov},
          {"cost_history", HistoryJson(s.cost_history)}};
}

std::string ResidualHistogramSvg(const std::vector<double>& r, const std::string& title) {
  return report::HistogramSvg(r, title, "px", "corners");
}

std::string CostHistorySvg(const std::vector<CostSample>& history, const std::string& title) {
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\">\n<text x=\"{}\" "
      "y=\"20\" font-size=\"14\">{}</text>\n",
      kW, kH, kMargin, HtmlEscape(title));
  double tmax = 1e-9, cmin = 1e300, cmax = 0;
  for (const CostSample& c : history) {
    if (!(c.cost > 0) || !std::isfinite(c.cost)) continue;
    tmax = std::max(tmax, c.time_s);
    cmin = std::min(cmin, c.cost);
    cmax = std::max(cmax, c.cost);
  }
  if (cmax <= 0) return svg + "<text x=\"50\" y=\"60\">no cost history</text></svg>\n";
  const double l0 = std::log10(cmin), l1 = std::max(std::log10(cmax), l0 + 1e-6);
  auto px = [&](const CostSample& c) {
    return std::pair<double, double>(
        kMargin + (kW - 2 * kMargin) * c.time_s / tmax,
        kH - kMargin - (kH - 2 * kMargin) * (std::log10(c.cost) - l0) / (l1 - l0));
  };
  // One polyline through all samples in time order, a marker per sample coloured by stage.
  const char* colours[] = {"#d04a4a", "#4a7bd0", "#3a9a4a", "#a05ac0", "#c08a2a"};
  std::map<std::string, int> stage_colour;
  std::string points;
  std::string marks;
  for (const CostSample& c : history) {
    if (!(c.cost > 0) || !std::isfinite(c.cost)) continue;
    const auto [x, y] = px(c);
    points += fmt::format("{:.1f},{:.1f} ", x, y);
    const int col =
        stage_colour.emplace(c.stage, static_cast<int>(stage_colour.size()) % 5).first->second;
    marks += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"/>\n", x, y,
                         colours[col]);
  }
  svg += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"#888\"/>\n", points) + marks;
  int k = 0;
  for (const auto& [stage, col] : stage_colour) {
    svg += fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"{}\">{}</text>\n",
                       kW - kMargin - 100, 40 + 14 * k++, colours[col], HtmlEscape(stage));
  }
  svg += fmt::format(
      "<text x=\"{}\" y=\"{}\" font-size=\"12\">cost {:.3g} .. {:.3g} (log), time 0 .. {:.3g} "
      "s</text>\n</svg>\n",
      kMargin, kH - 12, cmin, cmax, tmax);
  return svg;
}

std::string IntrinsicsReportHtml(const IntrinsicsResult& result) {
  std::vector<std::vector<std::string>> models;
  for (const ModelFit& f : result.fits) {
    models.push_back({f.model, fmt::format("{:.4f}", f.rms_px),
                      fmt::format("{:.3f}", f.initial_rms_px), std::to_string(f.iterations),
                      fmt::format("{:.2f}", f.time_s), std::to_string(f.observations_used)});
  }
  std::string body =
      "<h2>Models</h2>\n" +
      report::HtmlTable({"model", "RMS px", "start px", "iterations", "time s", "corners"}, models);
  for (const ModelFit& f : result.fits) {
    std::vector<std::vector<std::string>> parameters;
    for (const FittedParameter& p : f.parameters) {
      parameters.push_back({p.name, fmt::format("{:.8g}", p.value),
                            p.fitted ? fmt::format("{:.3g}", p.sigma) : "fixed"});
    }
    body +=
        fmt::format("<h2>{}</h2>\n<p>{}</p>\n", HtmlEscape(f.model),
                    HtmlEscape(f.message + (f.covariance_ok ? "" : "; " + f.covariance_message)));
    body += report::HtmlTable({"parameter", "value", "sigma"}, parameters) +
            ResidualHistogramSvg(f.residuals_px, f.model + ": |residual|, px") +
            CostHistorySvg(f.cost_history, f.model + ": cost against time");
  }
  return HtmlPage("Intrinsic calibration", body);
}

std::string BundleReportHtml(const BundleResult& result) {
  const BundleSummary& s = result.summary;
  std::string body = fmt::format("<p>{}</p>\n", HtmlEscape(s.BriefReport()));
  body += ResidualHistogramSvg(result.residuals_px, "|reprojection error|, px");
  body += CostHistorySvg(s.cost_history, "joint cost against time");
  if (!s.rounds.empty()) {
    std::vector<std::vector<std::string>> rounds;
    for (const AlternationRound& r : s.rounds) {
      rounds.push_back({std::to_string(r.round), fmt::format("{:.2f}", r.time_s),
                        fmt::format("{:.6g}", r.cost),
                        fmt::format("{:.3f}", r.max_pose_change_m * 1e3),
                        fmt::format("{:.3f}", r.max_fiducial_change_m * 1e3)});
    }
    body += fmt::format("<h2>Alternation rounds</h2>\n<p>{} frames in the fiducial step.</p>\n",
                        s.fiducial_step_frames) +
            report::HtmlTable({"round", "time s", "joint cost", "largest camera move mm",
                               "largest fiducial move mm"},
                              rounds);
  }
  if (!s.covariances.empty()) {
    std::vector<std::vector<std::string>> sds;
    for (const PoseCovariance& c : s.covariances) {
      std::vector<std::string> row = {std::to_string(c.frame)};
      for (int i = 0; i < 6; ++i) {
        const double sd = std::sqrt(std::max(0.0, c.covariance(i, i)));
        row.push_back(fmt::format("{:.3f}", i < 3 ? sd * 1e3 : sd * 180.0 / M_PI));
      }
      sds.push_back(std::move(row));
    }
    body += "<h2>Pose standard deviations</h2>\n" +
            report::HtmlTable({"frame", "x mm", "y mm", "z mm", "rx deg", "ry deg", "rz deg"}, sds);
  }
  return HtmlPage("Bundle adjustment", body);
}

}  // namespace soi::calib
