// `soi eval poses DATASET --truth TRUTH.csv [--poses bundle.json] [--svg FILE] [--json]`: the live
// pose recorded in a capture (or a bundle adjustment's, with --poses) against the simulator's
// truth log (soi-sim --truth-log, CSV form), interpolated at each frame's stamp (the cart runs on
// simulator time under clock: sim). Prints RMS, 95th percentile and maximum of the position and
// heading errors and draws the error along the run.
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/run/run.hpp"
#include "soi/host/export/export.hpp"
#include "soi/host/report/html.hpp"
#include "truth_log.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "eval";  // Fail's prefix: "soi eval: ..."

void WriteSvg(const std::string& path, const std::vector<double>& t, const std::vector<double>& ep,
              const std::vector<double>& eh) {
  const double w = 900, h = 360, m = 50;
  const double t0 = t.front(), t1 = std::max(t.back(), t0 + 1e-9);
  const double pmax = std::max(1e-3, *std::max_element(ep.begin(), ep.end())) * 1.1;
  const double hmax = std::max(1e-3, *std::max_element(eh.begin(), eh.end())) * 1.1;
  report::SvgCanvas svg(w, h);
  svg.Line(m, h - m, w - m, h - m, "black");
  svg.Line(m, m, m, h - m, "black");
  svg.Text(w / 2, h - 15, fmt::format("time (s), {:g} to {:g}", t0, t1), "", "middle");
  svg.Text(m, m - 10, fmt::format("position error (mm), axis max {:g}", pmax * 1e3), "#1f77b4");
  svg.Text(w - m, m - 10, fmt::format("heading error (deg), axis max {:g}", hmax), "#d62728",
           "end");
  // Each error on its own axis: 0 at the bottom, its axis max at the top.
  const auto curve = [&](const std::vector<double>& e, double emax, const char* colour) {
    std::vector<double> xs, ys;
    for (std::size_t i = 0; i < e.size(); ++i) {
      xs.push_back(m + (t[i] - t0) / (t1 - t0) * (w - 2 * m));
      ys.push_back(h - m - e[i] / emax * (h - 2 * m));
    }
    svg.Polyline(xs, ys, colour, 1);
  };
  curve(ep, pmax, "#1f77b4");
  curve(eh, hmax, "#d62728");
  if (Status s = report::WriteTextFile(path, svg.Finish()); !s.ok())
    Fail(kCommand, kExitOutputError, s.ToString());
}

// The planar motion (and with `scale` the similarity) that best maps the estimated positions
// onto the true ones, and the RMS left after it: what of the error is the run's placement in the
// world (the gauge its fiducial priors leave) and what its shape.
struct Alignment {
  double rms_m = 0, rotation_deg = 0, shift_m = 0, scale = 1;
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();  // truth = scale R(rotation) est + this
};
Alignment Align(const std::vector<Eigen::Vector2d>& est, const std::vector<Eigen::Vector2d>& tru,
                bool scale) {
  Alignment a;
  if (est.empty()) return a;
  Eigen::Vector2d me = Eigen::Vector2d::Zero(), mt = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < est.size(); ++i) {
    me += est[i];
    mt += tru[i];
  }
  me /= static_cast<double>(est.size());
  mt /= static_cast<double>(est.size());
  double sxx = 0, sxy = 0, see = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const Eigen::Vector2d e = est[i] - me, g = tru[i] - mt;
    sxx += e.dot(g);
    sxy += e.x() * g.y() - e.y() * g.x();
    see += e.squaredNorm();
  }
  const double th = std::atan2(sxy, sxx);
  a.scale = scale && see > 0 ? std::hypot(sxx, sxy) / see : 1.0;
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(th).toRotationMatrix();
  double s2 = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const Eigen::Vector2d m = mt + a.scale * R * (est[i] - me);
    s2 += (m - tru[i]).squaredNorm();
    a.shift_m = std::max(a.shift_m, (m - est[i]).norm());
  }
  a.rms_m = std::sqrt(s2 / static_cast<double>(est.size()));
  a.translation = mt - a.scale * R * me;
  a.rotation_deg = th * 180 / std::numbers::pi;
  return a;
}

}  // namespace

void RegisterEvalCommands(CLI::App& app) {
  CLI::App* eval = app.add_subcommand("eval", "accuracy against the simulator's ground truth");
  eval->require_subcommand(1);
  struct Args {
    std::string dataset, truth, svg, poses;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* poses = eval->add_subcommand("poses", "live pose of a capture against a truth log");
  poses->add_option("DATASET", a->dataset, "capture dataset directory")->required();
  poses->add_option("--truth", a->truth, "soi-sim --truth-log CSV")->required();
  poses->add_option("--poses", a->poses, "a bundle.json of `soi bundle` (default: live poses)");
  poses->add_option("--svg", a->svg, "write the error along the run as SVG");
  poses->add_flag("--json", a->json, "print the figures as JSON");
  poses->callback([a] {
    auto reader = dataset::DatasetReader::Open(a->dataset);
    if (!reader.ok())
      Fail(kCommand, kExitCannotOpen,
           "cannot open dataset " + a->dataset + ": " + reader.status().ToString());
    auto truth_log = ReadTruthLog(a->truth);
    if (!truth_log.ok())
      Fail(kCommand,
           truth_log.status().code() == StatusCode::kIoError ? kExitCannotOpen : kExitCorrupt,
           truth_log.status().message());
    const std::vector<TruthSample>& truth = *truth_log;
    std::vector<double> t, ep, eh;
    std::vector<Eigen::Vector2d> est, tru;
    std::size_t invalid = 0;
    auto add = [&](const dataset::FrameRecord& r, double x, double y, double yaw) {
      const double ts = static_cast<double>(r.capture_time_ns) * 1e-9;
      const TruthSample s = TruthAt(truth, ts);
      t.push_back(ts);
      est.emplace_back(x, y);
      tru.emplace_back(s.x, s.y);
      ep.push_back(std::hypot(x - s.x, y - s.y));
      eh.push_back(std::abs(geom::WrapAngle(yaw - s.yaw)) * 180 / std::numbers::pi);
    };
    // The live poses leave out the frames the cart flagged without a fix, and count them.
    std::vector<run::FramePose> frames;
    if (!a->poses.empty()) {
      auto bundle = run::BundlePoses(**reader, a->poses);
      if (!bundle.ok()) Fail(kCommand, kExitCorrupt, bundle.status().message());
      frames = std::move(*bundle);
      invalid = (*reader)->frame_count() - frames.size();
    } else {
      frames = run::LivePoses(**reader, 1, &invalid);
    }
    for (const run::FramePose& p : frames) {
      const geom::SE2d planar = geom::ProjectToSE2(p.T_world_camera);
      add((*reader)->record(p.index), planar.x, planar.y, planar.theta);
    }
    if (t.empty()) Fail(kCommand, kExitCorrupt, a->dataset + ": no frame has a live pose");
    auto rms = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x * x;
      return std::sqrt(s / static_cast<double>(v.size()));
    };
    const Alignment rigid = Align(est, tru, false), similar = Align(est, tru, true);
    nlohmann::json j = {{"frames", t.size()},
                        {"frames_without_pose", invalid},
                        {"position_rms_m", rms(ep)},
                        {"position_p95_m", Percentile(ep, 0.95)},
                        {"position_max_m", *std::max_element(ep.begin(), ep.end())},
                        {"heading_rms_deg", rms(eh)},
                        {"heading_p95_deg", Percentile(eh, 0.95)},
                        {"heading_max_deg", *std::max_element(eh.begin(), eh.end())},
                        {"aligned_position_rms_m", rigid.rms_m},
                        {"aligned_rotation_deg", rigid.rotation_deg},
                        {"aligned_shift_m", rigid.shift_m},
                        {"similarity_position_rms_m", similar.rms_m},
                        {"similarity_scale", similar.scale},
                        // Where the run's map frame lies in the world: the rigid alignment's
                        // motion (soi render --truth-frame X,Y,YAW_DEG scores in the map frame).
                        {"map_to_truth",
                         {{"x_m", rigid.translation.x()},
                          {"y_m", rigid.translation.y()},
                          {"yaw_deg", rigid.rotation_deg}}}};
    if (!a->svg.empty()) WriteSvg(a->svg, t, ep, eh);
    if (a->json) {
      std::printf("%s\n", j.dump(2).c_str());
      return;
    }
    std::printf("%s pose against truth, %zu frames (%zu without a pose):\n",
                a->poses.empty() ? "live" : "bundle-adjusted", t.size(), invalid);
    std::printf("  position  RMS %.1f mm   p95 %.1f mm   max %.1f mm\n", rms(ep) * 1e3,
                Percentile(ep, 0.95) * 1e3, j["position_max_m"].get<double>() * 1e3);
    std::printf("  heading   RMS %.3f deg  p95 %.3f deg  max %.3f deg\n", rms(eh),
                Percentile(eh, 0.95), j["heading_max_deg"].get<double>());
    std::printf(
        "  position after the best rigid 2-D alignment (%.1f mm, %.3f deg) RMS %.1f mm; after the "
        "best similarity (scale %.5f) RMS %.1f mm\n",
        rigid.shift_m * 1e3, rigid.rotation_deg, rigid.rms_m * 1e3, similar.scale,
        similar.rms_m * 1e3);
  });
}

}  // namespace soi::cli
