// `soi error-model DATASET --out DIR [--poses bundle.json] [--intrinsics intrinsics.json
// [--model NAME]] [--pixel-bound PX] [--fiducial-bound M] [--truth TRUTH.csv] [--step N]`: the
// per-image pose error bound (host/errormodel, docs/error-model.md) of every frame with a pose
// (the records' live poses, or a bundle adjustment's poses and fiducials), written as
// DIR/error_model.json and a map DIR/error_model.svg (the path coloured by bound, the
// fiducials); with a truth log, the true error beside each bound and the figures that say
// whether the bound is conservative and how tight.
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/core/parallel.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/run/run.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/calibration/report.hpp"
#include "soi/host/errormodel/error_model.hpp"
#include "soi/host/export/export.hpp"
#include "truth_log.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "error-model";  // Fail's prefix: "soi error-model: ..."

struct Args {
  std::string dataset, out, truth, poses, intrinsics, model = "paraboloid_nontelecentric";
  double pixel_bound = 1.0;
  double fiducial_bound = 0.01;
  bool pixel_bound_given = false, fiducial_bound_given = false;
  std::string pixel_bound_source = "default", fiducial_bound_source = "default";
  int step = 1;
  int threads = 2;
};

struct FrameBound {
  std::uint64_t frame_number = 0;
  double t = 0;
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  errormodel::RegionBound bound;
  double true_error = -1;  // -1: no truth
};

// Bound colour: green (small) to red (the largest finite bound); grey when unbounded.
std::string Colour(double v, double vmax) {
  if (!std::isfinite(v)) return "#999999";
  const double f = std::clamp(v / std::max(vmax, 1e-9), 0.0, 1.0);
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x30", static_cast<int>(255 * f),
                static_cast<int>(200 * (1 - f)));
  return buf;
}

void WriteMap(const std::string& path, const std::vector<FrameBound>& frames,
              const std::vector<calib::FiducialPrior>& fiducials, double vmax) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  auto grow = [&](double x, double y) {
    x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
  };
  for (const FrameBound& f : frames) grow(f.xy.x(), f.xy.y());
  for (const calib::FiducialPrior& p : fiducials)
    grow(p.T_world_tag.translation().x(), p.T_world_tag.translation().y());
  const double w = 900, m = 40;
  const double s = (w - 2 * m) / std::max({x1 - x0, y1 - y0, 1e-6});
  const double h = (y1 - y0) * s + 2 * m + 30;
  auto X = [&](double x) { return m + (x - x0) * s; };
  auto Y = [&](double y) { return h - 30 - m - (y - y0) * s; };
  std::ofstream f(path);
  if (!f) Fail(kCommand, kExitOutputError, "cannot write " + path);
  f << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h
    << "' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' "
       "fill='white'/>\n";
  for (const FrameBound& fb : frames)
    f << "<circle cx='" << X(fb.xy.x()) << "' cy='" << Y(fb.xy.y()) << "' r='2' fill='"
      << Colour(fb.bound.bound_m, vmax) << "'/>\n";
  for (const calib::FiducialPrior& p : fiducials) {
    const auto& t = p.T_world_tag.translation();
    f << "<rect x='" << X(t.x()) - 4 << "' y='" << Y(t.y()) - 4
      << "' width='8' height='8' fill='black'><title>" << p.family << " " << p.id
      << "</title></rect>\n";
  }
  f << "<text x='" << m << "' y='" << h - 10 << "'>pose error bound per image: green 0 to red "
    << vmax * 1e3 << " mm; grey: unbounded; black squares: fiducials</text>\n</svg>\n";
}

// The camera of `model` in `soi calibrate intrinsics`' output.
camera::CameraSpec IntrinsicsOrFail(const std::string& path, const std::string& model) {
  std::ifstream in(path);
  if (!in) Fail(kCommand, kExitCannotOpen, "cannot read " + path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) Fail(kCommand, kExitCannotOpen, path + ": not JSON");
  if (!j.is_object() || !j.contains("fits") || !j["fits"].is_array())
    Fail(kCommand, kExitCannotOpen,
         path + ": field \"fits\": expected the list `soi calibrate intrinsics` writes");
  for (const nlohmann::json& f : j["fits"]) {
    if (!f.is_object() || f.value("model", "") != model) continue;
    auto spec = camera::CameraSpecFromJson(f.value("camera_intrinsics", nlohmann::json()),
                                           path + ": camera_intrinsics");
    if (!spec.ok()) Fail(kCommand, kExitCannotOpen, spec.status().ToString());
    return *spec;
  }
  Fail(kCommand, kExitCannotOpen, path + ": fits: no fit of model " + model);
}

// The adjusted fiducial positions of a bundle.json replace the tape-measured ones: the bound
// must be taken around the map the poses were solved against.
// 3-D Gaussian: the radius holding 99.9 % of it is 4.03 sigma (chi-square, 3 degrees of freedom).
constexpr double kFiducialSigmas999 = 4.03;

// The bounds a bundle adjustment's own statistics give, for the bounds not set on the command
// line: the detections' from the 99.9th percentile of its corner reprojection residuals (a tag
// centre, from four corners, errs less than a corner). A bound the file lacks keeps its
// default. Names what it used in the *_source fields.
void BoundsFromBundle(const nlohmann::json& j, Args* a) {
  const nlohmann::json* s = j.contains("summary") ? &j["summary"] : nullptr;
  if (!a->pixel_bound_given && s != nullptr && s->is_object() && s->contains("residual_px_p999") &&
      (*s)["residual_px_p999"].is_number()) {
    const double v = (*s)["residual_px_p999"].get<double>();
    if (std::isfinite(v) && v > 0) {
      a->pixel_bound = v;
      a->pixel_bound_source = "the bundle's 99.9th percentile corner residual";
    }
  }
  if (a->fiducial_bound_given || !j["fiducials"].is_array()) return;
  double worst = -1;
  for (const nlohmann::json& t : j["fiducials"]) {
    if (!t.is_object() || !t.contains("position_covariance")) continue;
    const nlohmann::json& c = t["position_covariance"];
    if (!c.is_array() || c.size() != 9) continue;
    Eigen::Matrix3d m;
    bool ok = true;
    for (int k = 0; k < 9 && ok; ++k) {
      ok = c[static_cast<std::size_t>(k)].is_number();
      if (ok) m(k / 3, k % 3) = c[static_cast<std::size_t>(k)].get<double>();
    }
    if (!ok || !m.allFinite()) continue;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (m + m.transpose()));
    worst = std::max(worst, std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff())));
  }
  // Not used as the bound: the marginal sigma is mostly the priors' common datum (every tag and
  // every pose shifted together), which the bound, taking each fiducial as independently off,
  // would count again per tag (measured on the gallery capture: a bound 4x looser than the
  // default). Reported, so the choice can be checked.
  if (worst > 0) {
    a->fiducial_bound_source = fmt::format(
        "default; the fitted fiducials' largest marginal sigma is {:.1f} mm, most of it the "
        "priors' common datum, {:.3f} m at 4.03 sigma",
        worst * 1e3, kFiducialSigmas999 * worst);
  }
}

void AdjustedFiducialsOrFail(const std::string& path, std::vector<calib::FiducialPrior>* fids,
                             Args* a) {
  std::ifstream in(path);
  if (!in) Fail(kCommand, kExitCannotOpen, "cannot read " + path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("fiducials") || !j["fiducials"].is_array())
    Fail(kCommand, kExitCannotOpen, path + ": fiducials: expected the array `soi bundle` writes");
  BoundsFromBundle(j, a);
  const nlohmann::json& tags = j["fiducials"];
  for (std::size_t k = 0; k < tags.size(); ++k) {
    const nlohmann::json& t = tags[k];
    const std::string where = path + ": fiducials[" + std::to_string(k) + "]";
    if (!t.is_object() || !t.contains("family") || !t["family"].is_string() || !t.contains("id") ||
        !t["id"].is_number_integer())
      Fail(kCommand, kExitCannotOpen, where + ": expected family (string) and id (integer)");
    const nlohmann::json* pos = t.contains("position") ? &t["position"] : nullptr;
    if (pos == nullptr || !pos->is_array() || pos->size() != 3 || !(*pos)[0].is_number() ||
        !(*pos)[1].is_number() || !(*pos)[2].is_number())
      Fail(kCommand, kExitCannotOpen, where + ": position: expected [x, y, z]");
    const Eigen::Vector3d p((*pos)[0].get<double>(), (*pos)[1].get<double>(),
                            (*pos)[2].get<double>());
    if (!p.allFinite()) Fail(kCommand, kExitCannotOpen, where + ": position: not finite");
    const std::string family = t["family"].get<std::string>();
    const int id = t["id"].get<int>();
    bool found = false;
    for (calib::FiducialPrior& f : *fids) {
      if (f.family != family || f.id != id) continue;
      f.T_world_tag = geom::SE3d(f.T_world_tag.rotation(), p);
      found = true;
    }
    if (!found)
      Fail(kCommand, kExitCannotOpen,
           where + ": " + family + " " + std::to_string(id) +
               " is not among the dataset's fiducials");
  }
}

// One frame's pose estimate: what the bound is taken around.
struct Estimate {
  std::size_t index = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

void Run(Args a) {
  auto reader = dataset::DatasetReader::Open(a.dataset);
  if (!reader.ok()) Fail(kCommand, kExitCannotOpen, reader.status().ToString());
  const dataset::DatasetReader& r = **reader;
  const std::string meta = a.dataset + "/metadata.json";
  camera::CameraSpec spec;
  if (!a.intrinsics.empty()) {
    spec = IntrinsicsOrFail(a.intrinsics, a.model);
  } else {
    auto s =
        camera::CameraSpecFromJson(r.metadata().camera_intrinsics, meta + ": camera_intrinsics");
    if (!s.ok()) Fail(kCommand, kExitCannotOpen, s.status().ToString());
    spec = *s;
  }
  auto cam = camera::CreateCameraModel(spec);
  if (!cam.ok())
    Fail(kCommand, kExitCannotOpen,
         (a.intrinsics.empty() ? meta + ": camera_intrinsics: "
                               : a.intrinsics + ": " + a.model + ": ") +
             cam.status().message());
  auto fids = calib::FiducialsFromJson(r.metadata().fiducials, meta);
  if (!fids.ok()) Fail(kCommand, kExitCannotOpen, fids.status().ToString());
  if (!a.poses.empty()) AdjustedFiducialsOrFail(a.poses, &*fids, &a);
  std::fprintf(stderr,
               "soi error-model: detection bound %.3f px (%s), fiducial bound %.4f m (%s)\n",
               a.pixel_bound, a.pixel_bound_source.c_str(), a.fiducial_bound,
               a.fiducial_bound_source.c_str());
  calib::CalibrationProblem lookup;  // for FindFiducial
  lookup.fiducials = *fids;
  const std::vector<std::string> families = calib::FiducialFamilies(*fids);
  std::vector<TruthSample> truth;
  if (!a.truth.empty()) {
    auto t = ReadTruthLog(a.truth);
    if (!t.ok())
      Fail(kCommand, t.status().code() == StatusCode::kIoError ? kExitCannotOpen : kExitCorrupt,
           t.status().message());
    truth = std::move(*t);
  }
  std::vector<Estimate> todo;
  if (!a.poses.empty()) {
    auto p = run::BundlePoses(r, a.poses, a.step);
    if (!p.ok()) Fail(kCommand, kExitCannotOpen, p.status().ToString());
    for (const run::FramePose& f : *p)
      todo.push_back({f.index, f.T_world_camera.translation(), f.T_world_camera.rotation()});
  } else {
    for (std::size_t k = 0; k < r.frame_count(); k += static_cast<std::size_t>(a.step)) {
      const dataset::FrameRecord& rec = r.record(k);
      if (rec.flags & dataset::kFlagPoseInvalid) continue;
      todo.push_back({k,
                      {rec.position[0], rec.position[1], rec.position[2]},
                      Eigen::Quaterniond(rec.orientation[0], rec.orientation[1], rec.orientation[2],
                                         rec.orientation[3])});
    }
  }
  if (todo.empty())
    Fail(kCommand, kExitCorrupt, (a.poses.empty() ? a.dataset : a.poses) + ": no frame has a pose");

  errormodel::ErrorModelOptions o;
  o.fiducial_bound_m = a.fiducial_bound;
  std::vector<FrameBound> out(todo.size());
  ProgressReporter progress("error model", static_cast<std::int64_t>(todo.size()));
  (void)ParallelFor(todo.size(), a.threads, [&](int, std::size_t i) {
    const Estimate& est = todo[i];
    const dataset::FrameRecord& rec = r.record(est.index);
    const Eigen::Quaterniond& q = est.rotation;
    std::vector<errormodel::BearingObs> obs;
    for (const dataset::FiducialDetection& d : rec.detections) {
      const int fi = d.family_id < families.size()
                         ? lookup.FindFiducial(families[d.family_id], static_cast<int>(d.tag_id))
                         : -1;
      if (fi < 0) continue;
      const Eigen::Vector2d px(d.centre[0], d.centre[1]);
      camera::Ray ray;
      if (!(*cam)->Unproject(px, &ray)) continue;
      obs.push_back({(*fids)[static_cast<std::size_t>(fi)].T_world_tag.translation(),
                     q.normalized() * ray.direction,
                     errormodel::AngularBound(**cam, px, a.pixel_bound)});
    }
    FrameBound& fb = out[i];
    fb.frame_number = rec.frame_number;
    fb.t = static_cast<double>(rec.capture_time_ns) * 1e-9;
    fb.xy = est.position.head<2>();
    fb.bound = errormodel::BoundRegion(fb.xy, est.position.z(), obs, o);
    if (!truth.empty()) {
      const TruthSample s = TruthAt(truth, fb.t);
      fb.true_error = std::hypot(fb.xy.x() - s.x, fb.xy.y() - s.y);
    }
    progress.Add();
    return Status::Ok();
  });
  progress.Finish();

  // Figures: bounds over the bounded frames, as metres and as a fraction of the environment's
  // diagonal (the bounding box of the path and the fiducials).
  std::vector<double> bounds, ratios;
  std::size_t within = 0, with_truth = 0;
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const FrameBound& f : out) {
    x0 = std::min(x0, f.xy.x()), y0 = std::min(y0, f.xy.y());
    x1 = std::max(x1, f.xy.x()), y1 = std::max(y1, f.xy.y());
    if (!f.bound.bounded) continue;
    bounds.push_back(f.bound.bound_m);
    if (f.true_error >= 0) {
      ++with_truth;
      within += f.true_error <= f.bound.bound_m;
      ratios.push_back(f.bound.bound_m / std::max(f.true_error, 1e-6));
    }
  }
  for (const calib::FiducialPrior& p : *fids) {
    const auto& t = p.T_world_tag.translation();
    x0 = std::min(x0, t.x()), y0 = std::min(y0, t.y());
    x1 = std::max(x1, t.x()), y1 = std::max(y1, t.y());
  }
  const double diagonal = std::hypot(x1 - x0, y1 - y0);
  const double vmax = bounds.empty() ? 0 : *std::max_element(bounds.begin(), bounds.end());
  nlohmann::json summary = {
      {"frames", out.size()},
      {"bounded", bounds.size()},
      {"pixel_bound_px", a.pixel_bound},
      {"fiducial_bound_m", a.fiducial_bound},
      {"pixel_bound_source", a.pixel_bound_source},
      {"fiducial_bound_source", a.fiducial_bound_source},
      {"poses", a.poses.empty() ? std::string("live") : a.poses},
      {"camera", a.intrinsics.empty() ? std::string("dataset") : a.intrinsics + " " + a.model},
      {"diagonal_m", diagonal},
      {"bound_min_m", bounds.empty() ? 0 : *std::min_element(bounds.begin(), bounds.end())},
      {"bound_median_m", Percentile(bounds, 0.5)},
      {"bound_p95_m", Percentile(bounds, 0.95)},
      {"bound_max_m", vmax},
      {"bound_min_of_diagonal",
       bounds.empty() ? 0 : *std::min_element(bounds.begin(), bounds.end()) / diagonal},
      {"bound_median_of_diagonal", Percentile(bounds, 0.5) / diagonal}};
  if (with_truth > 0) {
    summary["true_error_within_bound"] = static_cast<double>(within) / with_truth;
    summary["bound_over_true_error_median"] = Percentile(ratios, 0.5);
  }
  nlohmann::json frames = nlohmann::json::array();
  for (const FrameBound& f : out) {
    nlohmann::json j = {{"frame_number", f.frame_number},
                        {"fiducials", f.bound.fiducials},
                        {"bounded", f.bound.bounded}};
    if (f.bound.bounded) j["bound_m"] = f.bound.bound_m;
    if (f.true_error >= 0) j["true_error_m"] = f.true_error;
    frames.push_back(j);
  }
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) Fail(kCommand, kExitOutputError, "cannot create " + a.out + ": " + ec.message());
  {
    std::ofstream f(a.out + "/error_model.json");
    f << nlohmann::json{{"format", "soi-error-model"},
                        {"format_version", 1},
                        {"summary", summary},
                        {"frames", frames}}
             .dump(1)
      << "\n";
    if (!f) Fail(kCommand, kExitOutputError, "cannot write " + a.out + "/error_model.json");
  }
  WriteMap(a.out + "/error_model.svg", out, *fids, vmax);
  std::printf(
      "error model: %zu frames, %zu bounded; bound median %.1f mm (%.5f of the %.1f m "
      "diagonal), p95 %.1f mm, min %.1f mm, max %.1f mm\n",
      out.size(), bounds.size(), Percentile(bounds, 0.5) * 1e3, Percentile(bounds, 0.5) / diagonal,
      diagonal, Percentile(bounds, 0.95) * 1e3, summary["bound_min_m"].get<double>() * 1e3,
      vmax * 1e3);
  if (with_truth > 0)
    std::printf(
        "  against the truth: true error within the bound in %.2f %% of %zu frames; "
        "median bound / true error %.2f\n",
        100.0 * static_cast<double>(within) / with_truth, with_truth, Percentile(ratios, 0.5));
  // The report: the bound map, the bound histogram and, with truth, bound and true error along
  // the path.
  {
    std::ifstream map_in(a.out + "/error_model.svg");
    const std::string map_svg((std::istreambuf_iterator<char>(map_in)), {});
    std::vector<double> bounds_mm, true_mm;
    report::PlotSeries bound_s{"bound", "#d04a4a", {}, {}},
        truth_s{"true error", "#4a7bd0", {}, {}};
    for (const FrameBound& f : out) {
      if (f.bound.bounded) bounds_mm.push_back(f.bound.bound_m * 1e3);
      if (f.true_error >= 0) true_mm.push_back(f.true_error * 1e3);
      const double t = f.t - (out.empty() ? 0 : out.front().t);
      if (f.bound.bounded) {
        bound_s.x.push_back(t);
        bound_s.y.push_back(f.bound.bound_m * 1e3);
      }
      if (f.true_error >= 0) {
        truth_s.x.push_back(t);
        truth_s.y.push_back(f.true_error * 1e3);
      }
    }
    std::string body = fmt::format(
        "<p>{} frames, {} bounded (pixel bound {} px, fiducial bound {} m); bound median {:.1f} "
        "mm ({:.5f} of the {:.1f} m diagonal), p95 {:.1f} mm, max {:.1f} mm.</p>\n",
        out.size(), bounds.size(), a.pixel_bound, a.fiducial_bound, Percentile(bounds, 0.5) * 1e3,
        Percentile(bounds, 0.5) / std::max(diagonal, 1e-9), diagonal,
        Percentile(bounds, 0.95) * 1e3, vmax * 1e3);
    if (with_truth > 0) {
      body += fmt::format(
          "<p>Against the truth: true error within the bound in {:.2f} % of {} frames; median "
          "bound / true error {:.2f}.</p>\n",
          100.0 * static_cast<double>(within) / static_cast<double>(with_truth), with_truth,
          Percentile(ratios, 0.5));
    }
    body += "<h2>Error-bound map over the floor</h2>\n" + map_svg;
    body += report::HistogramSvg(bounds_mm, "pose error bound per image", "mm", "frames");
    if (with_truth > 0) {
      body += report::HistogramSvg(true_mm, "true position error per image", "mm", "frames");
      body += report::LinePlotSvg({bound_s, truth_s}, "bound and true error along the path",
                                  "time s", "mm");
    } else {
      body += report::LinePlotSvg({bound_s}, "bound along the path", "time s", "mm");
    }
    const Status w = report::WriteTextFile(a.out + "/error_model.html",
                                           report::HtmlPage("Per-image pose error bound", body));
    if (!w.ok()) Fail(kCommand, kExitOutputError, w.ToString());
  }
  std::printf("wrote %s/error_model.json, %s/error_model.svg and %s/error_model.html\n",
              a.out.c_str(), a.out.c_str(), a.out.c_str());
}

}  // namespace

void RegisterErrorModelCommands(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand("error-model",
                                   "Per-image pose error bound from detection and fiducial bounds");
  c->add_option("dataset", a->dataset, "Capture dataset directory")->required();
  c->add_option("--out", a->out, "Output directory")->required();
  CLI::Option* pb =
      c->add_option("--pixel-bound", a->pixel_bound,
                    "Bound of a detection's error (px; default 1, or with --poses the bundle's "
                    "99.9th percentile corner residual)")
          ->check(CLI::Range(0.0, 100.0));
  CLI::Option* fb =
      c->add_option("--fiducial-bound", a->fiducial_bound,
                    "Bound of a mapped fiducial's distance from its true position (m)")
          ->check(CLI::Range(0.0, 10.0));
  c->add_option("--poses", a->poses,
                "bundle.json from `soi bundle`: its poses and fiducials (default: live poses)");
  c->add_option("--intrinsics", a->intrinsics,
                "intrinsics.json from `soi calibrate intrinsics` (default: the dataset's camera)");
  c->add_option("--model", a->model, "Which fit of --intrinsics to use");
  c->add_option("--truth", a->truth, "soi-sim --truth-log CSV: compare with the true error");
  c->add_option("--step", a->step, "Every N-th frame")->check(CLI::Range(1, 1000000));
  c->add_option("--threads", a->threads, "Worker threads")->check(CLI::Range(1, 256));
  c->callback([a, pb, fb] {
    a->pixel_bound_given = pb->count() > 0;
    a->fiducial_bound_given = fb->count() > 0;
    if (a->pixel_bound_given) a->pixel_bound_source = "--pixel-bound";
    if (a->fiducial_bound_given) a->fiducial_bound_source = "--fiducial-bound";
    Run(*a);
  });
}

}  // namespace soi::cli
