#include "soi/host/errormodel/controller.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <vector>

#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/core/parallel.hpp"
#include "soi/common/core/stats.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/run/run.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/report/html.hpp"

namespace soi::errormodel {
namespace {

struct FrameBound {
  std::uint64_t frame_number = 0;
  double t = 0;
  Vec2d xy = Vec2d::Zero();
  RegionBound bound;
  double true_error = -1;  // -1: no truth
};

// The bounds in force and where each came from.
struct Bounds {
  double pixel_px = 1.0, fiducial_m = 0.01;
  std::string pixel_source = "default", fiducial_source = "default";
};

// Bound colour: green (small) to red (the largest finite bound); grey when unbounded.
std::string Colour(double v, double vmax) {
  if (!std::isfinite(v)) return "#999999";
  const double f = std::clamp(v / std::max(vmax, 1e-9), 0.0, 1.0);
  return fmt::format("#{:02x}{:02x}30", static_cast<int>(255 * f), static_cast<int>(200 * (1 - f)));
}

std::string MapSvg(const std::vector<FrameBound>& frames,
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
  report::SvgCanvas svg(w, h);
  for (const FrameBound& fb : frames)
    svg.Circle(X(fb.xy.x()), Y(fb.xy.y()), 2, Colour(fb.bound.bound_m, vmax));
  for (const calib::FiducialPrior& p : fiducials) {
    const auto& t = p.T_world_tag.translation();
    svg.Rect(X(t.x()) - 4, Y(t.y()) - 4, 8, 8, "black", p.family + " " + std::to_string(p.id));
  }
  svg.Text(m, h - 10,
           fmt::format("pose error bound per image: green 0 to red {:g} mm; grey: unbounded; "
                       "black squares: fiducials",
                       vmax * 1e3));
  return svg.Finish();
}

Result<nlohmann::json> ReadJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) return IoError("cannot read " + path);
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) return ParseError(path + ": not JSON");
  return j;
}

// The camera of `model` in `soi calibrate intrinsics`' output.
Result<camera::CameraSpec> IntrinsicsFromFile(const std::string& path, const std::string& model) {
  SOI_ASSIGN_OR_RETURN(const nlohmann::json j, ReadJson(path));
  if (!j.is_object() || !j.contains("fits") || !j["fits"].is_array()) {
    return ParseError(path +
                      ": field \"fits\": expected the list `soi calibrate intrinsics` writes");
  }
  for (const nlohmann::json& f : j["fits"]) {
    if (!f.is_object() || !f.contains("model") || !f["model"].is_string() ||
        f["model"].get<std::string>() != model)
      continue;
    return camera::CameraSpecFromJson(f.value("camera_intrinsics", nlohmann::json()),
                                      path + ": camera_intrinsics");
  }
  return NotFound(path + ": fits: no fit of model " + model);
}

// 3-D Gaussian: the radius holding 99.9 % of it is 4.03 sigma (chi-square, 3 degrees of freedom).
constexpr double kFiducialSigmas999 = 4.03;

// The bounds a bundle adjustment's own statistics give, for the bounds not set in the options:
// the detections' from the 99.9th percentile of its corner reprojection residuals (a tag centre,
// from four corners, errs less than a corner). A bound the file lacks keeps its default.
void BoundsFromBundle(const nlohmann::json& j, const ErrorModelRunOptions& o, Bounds* b) {
  const nlohmann::json* s = j.contains("summary") ? &j["summary"] : nullptr;
  if (!o.pixel_bound_px && s != nullptr && s->is_object() && s->contains("residual_px_p999") &&
      (*s)["residual_px_p999"].is_number()) {
    const double v = (*s)["residual_px_p999"].get<double>();
    if (std::isfinite(v) && v > 0) {
      b->pixel_px = v;
      b->pixel_source = "the bundle's 99.9th percentile corner residual";
    }
  }
  if (o.fiducial_bound_m || !j["fiducials"].is_array()) return;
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
    b->fiducial_source = fmt::format(
        "default; the fitted fiducials' largest marginal sigma is {:.1f} mm, most of it the "
        "priors' common datum, {:.3f} m at 4.03 sigma",
        worst * 1e3, kFiducialSigmas999 * worst);
  }
}

// The adjusted fiducial positions of a bundle.json replace the tape-measured ones: the bound
// must be taken around the map the poses were solved against.
// `j`: the parsed bundle.json at `o.poses`.
Status AdjustFiducials(const ErrorModelRunOptions& o, const nlohmann::json& j,
                       std::vector<calib::FiducialPrior>* fids, Bounds* b) {
  const std::string& path = o.poses;
  if (!j.is_object() || !j.contains("fiducials") || !j["fiducials"].is_array())
    return ParseError(path + ": fiducials: expected the array `soi bundle` writes");
  BoundsFromBundle(j, o, b);
  const nlohmann::json& tags = j["fiducials"];
  for (std::size_t k = 0; k < tags.size(); ++k) {
    const nlohmann::json& t = tags[k];
    const std::string where = path + ": fiducials[" + std::to_string(k) + "]";
    if (!t.is_object() || !t.contains("family") || !t["family"].is_string() || !t.contains("id") ||
        !t["id"].is_number_integer())
      return ParseError(where + ": expected family (string) and id (integer)");
    const nlohmann::json* pos = t.contains("position") ? &t["position"] : nullptr;
    if (pos == nullptr || !pos->is_array() || pos->size() != 3 || !(*pos)[0].is_number() ||
        !(*pos)[1].is_number() || !(*pos)[2].is_number())
      return ParseError(where + ": position: expected [x, y, z]");
    const Vec3d p((*pos)[0].get<double>(), (*pos)[1].get<double>(), (*pos)[2].get<double>());
    if (!p.allFinite()) return ParseError(where + ": position: not finite");
    const std::string family = t["family"].get<std::string>();
    const int id = t["id"].get<int>();
    bool found = false;
    for (calib::FiducialPrior& f : *fids) {
      if (f.family != family || f.id != id) continue;
      f.T_world_tag = geom::SE3d(f.T_world_tag.rotation(), p);
      found = true;
    }
    if (!found) {
      return NotFound(
          fmt::format("{}: {} {} is not among the dataset's fiducials", where, family, id));
    }
  }
  return Status::Ok();
}

// The horizontal position covariance of each frame a bundle.json's `pose_covariances` hold, by
// frame number (each entry's `frame` indexes its `frames`; the 6x6 is translation first).
Result<std::map<std::uint64_t, Eigen::Matrix2d>> PoseCovariances(const nlohmann::json& j,
                                                                 const std::string& path) {
  if (!j.contains("pose_covariances") || !j["pose_covariances"].is_array() ||
      !j.contains("frames") || !j["frames"].is_array())
    return ParseError(path + ": pose_covariances: expected the array `soi bundle` writes");
  const nlohmann::json& frames = j["frames"];
  std::map<std::uint64_t, Eigen::Matrix2d> out;
  for (std::size_t k = 0; k < j["pose_covariances"].size(); ++k) {
    const nlohmann::json& c = j["pose_covariances"][k];
    const std::string where = path + ": pose_covariances[" + std::to_string(k) + "]";
    if (!c.is_object() || !c.contains("frame") || !c["frame"].is_number_unsigned() ||
        !c.contains("covariance") || !c["covariance"].is_array() || c["covariance"].size() != 36)
      return ParseError(where + ": expected frame (index) and covariance (36 numbers)");
    const auto f = c["frame"].get<std::size_t>();
    if (f >= frames.size() || !frames[f].contains("frame_number"))
      return ParseError(where + ": frame " + std::to_string(f) + " is not among its frames");
    Eigen::Matrix2d m;
    for (int r = 0; r < 2; ++r) {
      for (int q = 0; q < 2; ++q) {
        const nlohmann::json& v = c["covariance"][static_cast<std::size_t>(r * 6 + q)];
        if (!v.is_number()) return ParseError(where + ": covariance: not a number");
        m(r, q) = v.get<double>();
      }
    }
    if (!m.allFinite()) return ParseError(where + ": covariance: not finite");
    out[frames[f]["frame_number"].get<std::uint64_t>()] = 0.5 * (m + m.transpose());
  }
  if (out.empty()) {
    return FailedPrecondition(path +
                              ": no pose covariances (run soi bundle --covariance-frames -1)");
  }
  return out;
}

// One frame's pose estimate: what the bound is taken around.
struct Estimate {
  std::size_t index = 0;
  Vec3d position = Vec3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

Result<std::vector<Estimate>> Estimates(const dataset::DatasetReader& r,
                                        const ErrorModelRunOptions& o) {
  std::vector<Estimate> todo;
  if (!o.poses.empty()) {
    SOI_ASSIGN_OR_RETURN(const std::vector<run::FramePose> p, run::BundlePoses(r, o.poses, o.step));
    for (const run::FramePose& f : p)
      todo.push_back({f.index, f.T_world_camera.translation(), f.T_world_camera.rotation()});
  } else {
    for (std::size_t k = 0; k < r.frame_count(); k += static_cast<std::size_t>(o.step)) {
      const dataset::FrameRecord& rec = r.record(k);
      if (rec.flags & dataset::kFlagPoseInvalid) continue;
      todo.push_back({k,
                      {rec.position[0], rec.position[1], rec.position[2]},
                      Eigen::Quaterniond(rec.orientation[0], rec.orientation[1], rec.orientation[2],
                                         rec.orientation[3])});
    }
  }
  if (todo.empty())
    return FailedPrecondition((o.poses.empty() ? o.dataset : o.poses) + ": no frame has a pose");
  return todo;
}

// The report: the figures, the bound map, the bound histogram and, with truth, bound and true
// error along the path.
std::string ReportBody(const ErrorModelRunSummary& s, const std::vector<FrameBound>& out,
                       const std::string& map_svg) {
  std::vector<double> bounds_mm, true_mm;
  report::PlotSeries bound_s{"bound", "#d04a4a", {}, {}}, truth_s{"true error", "#4a7bd0", {}, {}};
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
      s.frames, s.bounded, s.pixel_bound_px, s.fiducial_bound_m, s.bound_median_m * 1e3,
      s.bound_median_m / std::max(s.diagonal_m, 1e-9), s.diagonal_m, s.bound_p95_m * 1e3,
      s.bound_max_m * 1e3);
  if (s.with_truth > 0) {
    body += fmt::format(
        "<p>Against the truth: true error within the bound in {:.2f} % of {} frames; median "
        "bound / true error {:.2f}.</p>\n",
        100.0 * s.true_error_within_bound, s.with_truth, s.bound_over_true_error_median);
  }
  body += "<h2>Error-bound map over the floor</h2>\n" + map_svg;
  body += report::HistogramSvg(bounds_mm, "pose error bound per image", "mm", "frames");
  if (s.with_truth > 0) {
    body += report::HistogramSvg(true_mm, "true position error per image", "mm", "frames");
    body += report::LinePlotSvg({bound_s, truth_s}, "bound and true error along the path", "time s",
                                "mm");
  } else {
    body += report::LinePlotSvg({bound_s}, "bound along the path", "time s", "mm");
  }
  return body;
}

}  // namespace

Result<BoundMethod> ParseBoundMethod(const std::string& name) {
  if (name == "region") return BoundMethod::kRegion;
  if (name == "covariance") return BoundMethod::kCovariance;
  return InvalidArgument("method '" + name + "': expected region or covariance");
}

const char* BoundMethodName(BoundMethod m) {
  return m == BoundMethod::kRegion ? "region" : "covariance";
}

Status ErrorModelRunOptions::Validate() const {
  if (dataset.empty()) return InvalidArgument("dataset: expected a capture dataset directory");
  if (out.empty()) return InvalidArgument("out: expected an output directory");
  if (!intrinsics.empty() && model.empty())
    return InvalidArgument("model: expected the name of a fit in the intrinsics file");
  if (pixel_bound_px && !(*pixel_bound_px >= 0 && *pixel_bound_px <= 100))
    return InvalidArgument(fmt::format("pixel_bound_px: {} is not in [0, 100]", *pixel_bound_px));
  if (fiducial_bound_m && !(*fiducial_bound_m >= 0 && *fiducial_bound_m <= 10)) {
    return InvalidArgument(
        fmt::format("fiducial_bound_m: {} is not in [0, 10] m", *fiducial_bound_m));
  }
  if (step < 1) return InvalidArgument(fmt::format("step: {} is not at least 1", step));
  if (method == BoundMethod::kCovariance && poses.empty())
    return InvalidArgument("poses: the covariance method needs a bundle.json with covariances");
  if (!(covariance_coverage > 0 && covariance_coverage < 1))
    return InvalidArgument(
        fmt::format("covariance_coverage: {} is not in (0, 1)", covariance_coverage));
  if (threads < 1 || threads > 256)
    return InvalidArgument(fmt::format("threads: {} is not in [1, 256]", threads));
  return Status::Ok();
}

Result<ErrorModelRunSummary> RunErrorModel(const ErrorModelRunOptions& o) {
  SOI_RETURN_IF_ERROR(o.Validate());
  SOI_ASSIGN_OR_RETURN(const auto reader, dataset::DatasetReader::Open(o.dataset));
  const dataset::DatasetReader& r = *reader;
  const std::string meta = o.dataset + "/metadata.json";
  camera::CameraSpec spec;
  if (!o.intrinsics.empty()) {
    SOI_ASSIGN_OR_RETURN(spec, IntrinsicsFromFile(o.intrinsics, o.model));
  } else {
    SOI_ASSIGN_OR_RETURN(spec, camera::CameraSpecFromJson(r.metadata().camera_intrinsics,
                                                          meta + ": camera_intrinsics"));
  }
  auto cam = camera::CreateCameraModel(spec);
  if (!cam.ok()) {
    return Status(cam.status().code(),
                  (o.intrinsics.empty() ? meta + ": camera_intrinsics: "
                                        : o.intrinsics + ": " + o.model + ": ") +
                      cam.status().message());
  }
  SOI_ASSIGN_OR_RETURN(std::vector<calib::FiducialPrior> fids,
                       calib::FiducialsFromJson(r.metadata().fiducials, meta));
  Bounds b;
  if (o.pixel_bound_px) b.pixel_px = *o.pixel_bound_px, b.pixel_source = "--pixel-bound";
  if (o.fiducial_bound_m)
    b.fiducial_m = *o.fiducial_bound_m, b.fiducial_source = "--fiducial-bound";
  // The bundle's file, read once for its fiducials and (kCovariance) its covariances.
  nlohmann::json bundle;
  if (!o.poses.empty()) {
    SOI_ASSIGN_OR_RETURN(bundle, ReadJson(o.poses));
    SOI_RETURN_IF_ERROR(AdjustFiducials(o, bundle, &fids, &b));
  }
  if (o.log) {
    o.log(fmt::format("detection bound {:.3f} px ({}), fiducial bound {:.4f} m ({})", b.pixel_px,
                      b.pixel_source, b.fiducial_m, b.fiducial_source));
  }
  calib::CalibrationProblem lookup;  // for FindFiducial
  lookup.fiducials = fids;
  const std::vector<std::string> families = calib::FiducialFamilies(fids);
  SOI_ASSIGN_OR_RETURN(const std::vector<Estimate> todo, Estimates(r, o));

  ErrorModelOptions eo;
  eo.fiducial_bound_m = b.fiducial_m;
  std::map<std::uint64_t, Eigen::Matrix2d> covariances;
  if (o.method == BoundMethod::kCovariance) {
    SOI_ASSIGN_OR_RETURN(covariances, PoseCovariances(bundle, o.poses));
  }
  // A 2-D Gaussian holds probability p within sqrt(-2 ln(1 - p)) sigmas.
  const double k_sigmas = std::sqrt(-2.0 * std::log1p(-o.covariance_coverage));
  const auto t_bound = std::chrono::steady_clock::now();
  std::vector<FrameBound> out(todo.size());
  ProgressReporter progress("error model", static_cast<std::int64_t>(todo.size()), o.progress);
  (void)ParallelFor(todo.size(), o.threads, [&](int, std::size_t i) {
    const Estimate& est = todo[i];
    const dataset::FrameRecord& rec = r.record(est.index);
    const Eigen::Quaterniond& q = est.rotation;
    std::vector<BearingObs> obs;
    for (const dataset::FiducialDetection& d : rec.detections) {
      const int fi = d.family_id < families.size()
                         ? lookup.FindFiducial(families[d.family_id], static_cast<int>(d.tag_id))
                         : -1;
      if (fi < 0) continue;
      const Vec2d px(d.centre[0], d.centre[1]);
      camera::Ray ray;
      if (!(*cam)->Unproject(px, &ray)) continue;
      obs.push_back({fids[static_cast<std::size_t>(fi)].T_world_tag.translation(),
                     q.normalized() * ray.direction, AngularBound(**cam, px, b.pixel_px)});
    }
    FrameBound& fb = out[i];
    fb.frame_number = rec.frame_number;
    fb.t = static_cast<double>(rec.capture_time_ns) * 1e-9;
    fb.xy = est.position.head<2>();
    if (o.method == BoundMethod::kRegion) {
      fb.bound = BoundRegion(fb.xy, est.position.z(), obs, eo);
    } else {
      fb.bound.fiducials = static_cast<int>(obs.size());
      const auto c = covariances.find(rec.frame_number);
      if (c != covariances.end()) {
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(c->second);
        fb.bound.bound_m = k_sigmas * std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
        fb.bound.bounded = std::isfinite(fb.bound.bound_m);
        fb.bound.estimate_in_region = true;
      }
    }
    if (o.true_position) fb.true_error = (fb.xy - o.true_position(fb.t)).norm();
    progress.Add();
    return Status::Ok();
  });
  progress.Finish();
  const double bound_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_bound).count();

  // Figures: bounds over the bounded frames, as metres and as a fraction of the environment's
  // diagonal (the bounding box of the path and the fiducials).
  std::vector<double> bounds, ratios;
  std::size_t within = 0;
  ErrorModelRunSummary s;
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const FrameBound& f : out) {
    x0 = std::min(x0, f.xy.x()), y0 = std::min(y0, f.xy.y());
    x1 = std::max(x1, f.xy.x()), y1 = std::max(y1, f.xy.y());
    if (!f.bound.bounded) continue;
    bounds.push_back(f.bound.bound_m);
    if (f.true_error >= 0) {
      ++s.with_truth;
      within += f.true_error <= f.bound.bound_m;
      ratios.push_back(f.bound.bound_m / std::max(f.true_error, 1e-6));
    }
  }
  for (const calib::FiducialPrior& p : fids) {
    const auto& t = p.T_world_tag.translation();
    x0 = std::min(x0, t.x()), y0 = std::min(y0, t.y());
    x1 = std::max(x1, t.x()), y1 = std::max(y1, t.y());
  }
  s.frames = out.size();
  s.bounded = bounds.size();
  s.method = BoundMethodName(o.method);
  s.bound_time_s = bound_time_s;
  s.pixel_bound_px = b.pixel_px;
  s.fiducial_bound_m = b.fiducial_m;
  s.pixel_bound_source = b.pixel_source;
  s.fiducial_bound_source = b.fiducial_source;
  s.diagonal_m = std::hypot(x1 - x0, y1 - y0);
  s.bound_min_m = bounds.empty() ? 0 : *std::min_element(bounds.begin(), bounds.end());
  s.bound_median_m = Percentile(bounds, 0.5);
  s.bound_p95_m = Percentile(bounds, 0.95);
  s.bound_max_m = bounds.empty() ? 0 : *std::max_element(bounds.begin(), bounds.end());
  if (s.with_truth > 0) {
    s.true_error_within_bound = static_cast<double>(within) / static_cast<double>(s.with_truth);
    s.bound_over_true_error_median = Percentile(ratios, 0.5);
  }
  nlohmann::json summary = {
      {"method", s.method},
      {"bound_time_s", s.bound_time_s},
      {"frames", s.frames},
      {"bounded", s.bounded},
      {"pixel_bound_px", s.pixel_bound_px},
      {"fiducial_bound_m", s.fiducial_bound_m},
      {"pixel_bound_source", s.pixel_bound_source},
      {"fiducial_bound_source", s.fiducial_bound_source},
      {"poses", o.poses.empty() ? std::string("live") : o.poses},
      {"camera", o.intrinsics.empty() ? std::string("dataset") : o.intrinsics + " " + o.model},
      {"diagonal_m", s.diagonal_m},
      {"bound_min_m", s.bound_min_m},
      {"bound_median_m", s.bound_median_m},
      {"bound_p95_m", s.bound_p95_m},
      {"bound_max_m", s.bound_max_m},
      {"bound_min_of_diagonal", s.bounded > 0 ? s.bound_min_m / s.diagonal_m : 0.0},
      {"bound_median_of_diagonal", s.bound_median_m / s.diagonal_m}};
  if (s.with_truth > 0) {
    summary["true_error_within_bound"] = s.true_error_within_bound;
    summary["bound_over_true_error_median"] = s.bound_over_true_error_median;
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
  std::filesystem::create_directories(o.out, ec);
  if (ec) return IoError("cannot create " + o.out + ": " + ec.message());
  s.json_path = o.out + "/error_model.json";
  s.svg_path = o.out + "/error_model.svg";
  s.html_path = o.out + "/error_model.html";
  SOI_RETURN_IF_ERROR(
      report::WriteTextFile(s.json_path, nlohmann::json{{"format", "soi-error-model"},
                                                        {"format_version", 1},
                                                        {"summary", summary},
                                                        {"frames", frames}}
                                                 .dump(1) +
                                             "\n"));
  const std::string map_svg = MapSvg(out, fids, s.bound_max_m);
  SOI_RETURN_IF_ERROR(report::WriteTextFile(s.svg_path, map_svg));
  SOI_RETURN_IF_ERROR(report::WriteTextFile(
      s.html_path, report::HtmlPage("Per-image pose error bound", ReportBody(s, out, map_svg))));
  return s;
}

}  // namespace soi::errormodel
