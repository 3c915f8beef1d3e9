// Tracking benchmarks on a rendered `gallery` run (1024 x 1024 paraboloid frames along the walk
// path, CartPhysics for the truth and the wheel rotations with slip):
//  1. ms per frame (p50, p99) of prediction + rectified patches against full-frame AprilTag
//     detection at decimation 1 and 2, with the detection rate of truly visible tags (predicted
//     from the true pose, footprint >= 12 px, the renderer's id buffer showing the whole tag
//     and no object in its quiet zone: IdCoverage >= SOI_TRACKING_BENCH_MIN_COVERAGE, 0.99);
//     every mode keeps a detection only at the same decision margin (TrackerOptions);
//  2. the live pose (tracker + filter) against truth for several patch sizes and full-frame
//     decimations: RMS position and heading error against tracking time per frame, written as
//     an SVG curve and a JSON summary next to --benchmark_out (or in the working directory).
// SOI_TRACKING_BENCH_FRAMES sets the number of frames (default 80, one every 0.5 s at 0.4 m/s);
// SOI_TRACKING_BENCH_DIAG=DIR logs every missed visible tag and writes its patch there.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench_out_dir.hpp"
#include "soi/cart/tracking/pose_filter.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/stats.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/track/offline_tracker.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace {

using namespace soi;
using namespace soi::fiducial;
using namespace soi::cart::tracking;

// The camera's image size: SOI_TRACKING_BENCH_SIZE (default 1024).
const int kSize = [] {
  const char* e = std::getenv("SOI_TRACKING_BENCH_SIZE");
  return e != nullptr && std::atoi(e) >= 128 ? std::atoi(e) : 1024;
}();
// A tag counts as visible when IdCoverage is at least this (SOI_TRACKING_BENCH_MIN_COVERAGE).
double MinCoverage() {
  const char* e = std::getenv("SOI_TRACKING_BENCH_MIN_COVERAGE");
  return e != nullptr ? std::atof(e) : 0.99;
}

struct Run {
  scene::Scene scene;
  std::unique_ptr<FiducialMap> map;
  std::vector<scene::Segment> walls;
  std::unique_ptr<camera::CameraModel> cam;
  sim::CartGeometry geo;
  geom::SE3d T_cart_camera;
  std::vector<image::Image> frames;               // gray8
  std::vector<geom::SE2d> truth;                  // cart pose at each frame
  std::vector<std::pair<double, double>> wheels;  // wheel rotation since the previous frame
  std::vector<std::vector<int>> visible;          // truly visible tags (>= 12 px) per frame
  // What the truth says about each truly visible tag, same order as `visible`.
  struct TagTruth {
    double footprint_px = 0, range_m = 0, view_deg = 0, coverage = 0;
    std::array<geom::Vec2d, 4> corners;  // projected from the true pose, the detector's order
    geom::Vec2d centre = geom::Vec2d::Zero();
  };
  std::vector<std::vector<TagTruth>> visible_truth;
  int occluded = 0;  // predicted from the true pose but not fully shown by the id buffer
};

// How much of a tag the camera really sees: the fraction of the pixels around it that show
// what they should in the renderer's id buffer. Inside its projected quad shrunk by 10 % (the
// edges bend a little in the catadioptric image) a pixel must show the tag itself; out to 1.25
// times the quad (the quiet zone, 10 / 8 of the black square for tag36h11) it must show no
// object (a bust or a column in front of the tag's border hides it from the detector as well).
double IdCoverage(const sim::RenderedFrame& rf, const PredictedTag& t) {
  std::array<geom::Vec2d, 4> inner, outer;
  geom::Vec2d lo = t.centre_px, hi = t.centre_px;
  for (std::size_t k = 0; k < 4; ++k) {
    inner[k] = t.centre_px + 0.9 * (t.corners[k] - t.centre_px);
    outer[k] = t.centre_px + 1.25 * (t.corners[k] - t.centre_px);
    lo = lo.cwiseMin(outer[k]);
    hi = hi.cwiseMax(outer[k]);
  }
  auto in_quad = [](const std::array<geom::Vec2d, 4>& q, double x, double y) {
    int pos = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      const geom::Vec2d e = q[(k + 1) % 4] - q[k], d = geom::Vec2d(x, y) - q[k];
      pos += e.x() * d.y() - e.y() * d.x() >= 0 ? 1 : 0;
    }
    return pos == 0 || pos == 4;
  };
  int total = 0, good = 0;
  for (int y = std::max(0, static_cast<int>(lo.y()));
       y <= std::min(rf.rgb.height() - 1, static_cast<int>(hi.y()) + 1); ++y) {
    for (int x = std::max(0, static_cast<int>(lo.x()));
         x <= std::min(rf.rgb.width() - 1, static_cast<int>(hi.x()) + 1); ++x) {
      if (!in_quad(outer, x, y)) continue;
      ++total;
      const sim::SurfaceId id = rf.IdAt(x, y);
      const bool self =
          id.kind == sim::SurfaceKind::kFiducial && static_cast<int>(id.index) == t.map_index;
      good += in_quad(inner, x, y) ? self : (self || id.kind != sim::SurfaceKind::kObject);
    }
  }
  return total > 0 ? static_cast<double>(good) / total : 0.0;
}

Run& GetRun() {
  static Run* run = [] {
    auto* r = new Run;
    auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.status().ToString().c_str());
      std::exit(1);
    }
    r->scene = *s;
    r->map = std::make_unique<FiducialMap>(*FiducialMap::FromScene(r->scene));
    r->walls = scene::FloorPlan(r->scene).walls();
    const double c = 0.5 * (kSize - 1);
    auto cam = camera::CreateCameraModel(
        {"paraboloid", 1, kSize, kSize, {{"focal_radius", 0.5 * kSize}, {"cx", c}, {"cy", c}}});
    if (!cam.ok()) std::exit(1);
    r->cam = std::move(cam).value();
    r->T_cart_camera = geom::SE3d(r->geo.camera_rotation, r->geo.camera_offset_m);
    auto renderer = sim::SceneRenderer::Create(r->scene);
    if (!renderer.ok()) std::exit(1);
    const int frames = std::getenv("SOI_TRACKING_BENCH_FRAMES") != nullptr
                           ? std::atoi(std::getenv("SOI_TRACKING_BENCH_FRAMES"))
                           : 80;
    const auto& path = r->scene.walk_path->points;
    const geom::Vec2d d0 = path[1] - path[0];
    sim::CartPhysics cart(r->geo, {}, {path[0].x(), path[0].y(), std::atan2(d0.y(), d0.x())}, 5);
    sim::SlipModel slip;
    slip.mean = 0.01;
    slip.stddev = 0.01;
    slip.encoder_noise_rad = 0.001;
    cart.SetSlip(slip);
    VisibilityOptions vis;
    vis.min_footprint_px = 12;
    VisibilityPredictor truth_pred(*r->map, r->walls, *r->cam, vis);
    const double min_coverage = MinCoverage();
    sim::RenderOptions opt;
    opt.read_noise = 0.004;
    std::size_t target = 1;
    const double dt = 0.02, rad = r->geo.wheel_diameter_m / 2, W = r->geo.track_width_m;
    double wl = 0, wr = 0;
    std::vector<PredictedTag> pred;
    for (int f = 0; f < frames; ++f) {
      for (int k = 0; k < 25; ++k) {  // 0.5 s between frames
        const geom::SE2d& p = cart.pose();
        if ((path[target] - p.translation()).norm() < 0.15 && target + 1 < path.size()) ++target;
        const geom::Vec2d to = path[target] - p.translation();
        const double err = geom::SE2d::WrapAngle(std::atan2(to.y(), to.x()) - p.theta);
        const double w = std::clamp(2.0 * err, -0.8, 0.8);
        const double v = std::abs(err) > 0.6 ? 0.05 : 0.4;
        const sim::StepResult st = cart.Step(dt, (v - w * W / 2) / rad, (v + w * W / 2) / rad);
        wl += st.left_wheel_rad;
        wr += st.right_wheel_rad;
      }
      r->wheels.emplace_back(wl, wr);
      wl = wr = 0;
      r->truth.push_back(cart.pose());
      opt.seed = static_cast<std::uint64_t>(f);
      sim::RenderedFrame rf;
      if (!renderer.value()->Render(*r->cam, cart.camera_pose(), opt, &rf).ok()) std::exit(1);
      image::Image gray(kSize, kSize, image::PixelFormat::kGray8);
      for (int y = 0; y < kSize; ++y) {
        const std::uint8_t* src = rf.rgb.row(y);
        std::uint8_t* dst = gray.row(y);
        for (int x = 0; x < kSize; ++x) {
          const std::uint8_t* px = src + std::ptrdiff_t{3} * x;
          dst[x] = static_cast<std::uint8_t>((px[0] + px[1] + px[2]) / 3);
        }
      }
      r->frames.push_back(std::move(gray));
      // Truly visible: predicted from the true pose with a footprint of 12 px or more, and the
      // renderer's id buffer showing the whole tag and its quiet zone (IdCoverage).
      truth_pred.Predict(cart.camera_pose(), &pred);
      std::vector<int> vis_ids;
      std::vector<Run::TagTruth> vis_truth;
      const geom::Vec3d eye = cart.camera_pose().translation();
      for (const auto& t : pred) {
        const MappedFiducial& mf = (*r->map)[static_cast<std::size_t>(t.map_index)];
        Run::TagTruth tt;
        tt.footprint_px = t.footprint_px;
        tt.range_m = t.range_m;
        tt.view_deg =
            std::acos(std::clamp(
                mf.pose.rotate(geom::Vec3d::UnitZ()).dot((eye - mf.centre()).normalized()), -1.0,
                1.0)) *
            180 / M_PI;
        tt.coverage = IdCoverage(rf, t);
        tt.corners = t.corners;
        tt.centre = t.centre_px;
        if (tt.coverage < min_coverage) {
          if (std::getenv("SOI_TRACKING_BENCH_DIAG") != nullptr) {
            std::printf(
                "occluded frame %d tag %d: footprint %.1f px, range %.2f m, coverage %.3f\n", f,
                t.map_index, tt.footprint_px, tt.range_m, tt.coverage);
          }
          ++r->occluded;
          continue;
        }
        vis_ids.push_back(t.map_index);
        vis_truth.push_back(tt);
      }
      r->visible.push_back(vis_ids);
      r->visible_truth.push_back(vis_truth);
    }
    std::printf(
        "gallery run: %d frames, %.1f m, ends at (%.2f, %.2f); %d predicted tags >= 12 px left "
        "out as occluded (id buffer)\n",
        frames, 0.4 * 0.5 * frames, cart.pose().x, cart.pose().y, r->occluded);
    return r;
  }();
  return *run;
}

struct DetectFigures {
  double p50 = 0, p99 = 0, rate = 0;
};
std::map<std::string, DetectFigures> g_detect;

// SOI_TRACKING_BENCH_DIAG=DIR: one line per missed visible tag (its truth and, for patches,
// what the detector made of the patch), and the patch as DIR/miss_<frame>_<tag>_<size>.png.
void ReportMiss(const Run& run, std::size_t f, std::size_t i, const TrackResult& res, int mode,
                const char* dir) {
  const int v = run.visible[f][i];
  const Run::TagTruth& t = run.visible_truth[f][i];
  std::printf(
      "miss %s frame %zu tag %d: footprint %.1f px, range %.2f m, view %.0f deg, "
      "coverage %.3f",
      mode == 0 ? "patch" : "full", f, v, t.footprint_px, t.range_m, t.view_deg, t.coverage);
  for (const PatchAttempt& a : res.attempts) {
    if (a.map_index != v) continue;
    std::printf("; patch %d x %d px, tag %.1f px in it, %d detections, margin %.1f", a.patch.width,
                a.patch.height, a.tag_px, a.detections, a.best_margin);
    const int w = a.patch.width, h = a.patch.height;
    std::vector<std::uint8_t> buf(static_cast<std::size_t>(w * h));
    image::Image im(w, h, image::PixelFormat::kGray8);
    const PatchRectifier rect(*run.cam);
    if (rect.Rectify(run.frames[f].view(), a.patch, buf.data()).ok()) {
      for (int y = 0; y < h; ++y)
        std::copy_n(buf.data() + static_cast<std::ptrdiff_t>(y) * w, w, im.row(y));
      const std::string name = std::string(dir) + "/miss_" + std::to_string(f) + "_" +
                               std::to_string(v) + "_" + std::to_string(w) + "x" +
                               std::to_string(h) + ".png";
      (void)image::WritePng(name, im.view());
    }
  }
  if (mode == 0 &&
      res.attempts.end() == std::find_if(res.attempts.begin(), res.attempts.end(),
                                         [&](const auto& a) { return a.map_index == v; })) {
    std::printf("; not predicted from the prior");
  }
  std::printf("\n");
}

// mode: 0 = prediction + patches, else full frame at that decimation.
void BM_Detect(benchmark::State& state) {
  Run& run = GetRun();
  const int mode = static_cast<int>(state.range(0));
  TrackerOptions opt;
  opt.patch_size = mode == 0 ? static_cast<int>(state.range(1)) : 64;
  auto tracker = FiducialTracker::Create(*run.map, run.walls, *run.cam, opt);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0, 1);
  TrackResult res;
  std::vector<double> ms;
  int visible = 0, found = 0;
  const char* diag = std::getenv("SOI_TRACKING_BENCH_DIAG");
  for (auto _ : state) {
    ms.clear();
    visible = found = 0;
    for (std::size_t f = 0; f < run.frames.size(); ++f) {
      // A prior as good as the live filter's: 2 cm and 0.5 degree off.
      geom::SE2d p = run.truth[f];
      p.x += 0.02 * n(rng);
      p.y += 0.02 * n(rng);
      p.theta += 0.0087 * n(rng);
      const PosePrior prior{geom::LiftToSE3(p, 0.0) * run.T_cart_camera, 0.03, 0.01};
      const auto t0 = std::chrono::steady_clock::now();
      const Status st = mode == 0
                            ? tracker.value()->TrackPredicted(run.frames[f].view(), prior, &res)
                            : tracker.value()->DetectFullFrame(run.frames[f].view(), mode, &res);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!st.ok()) state.SkipWithError(st.ToString().c_str());
      for (std::size_t i = 0; i < run.visible[f].size(); ++i) {
        const int v = run.visible[f][i];
        ++visible;
        int hit = 0;
        for (const auto& b : res.bearings) hit += b.map_index == v ? 1 : 0;
        found += hit;
        if (hit == 0 && diag != nullptr) ReportMiss(run, f, i, res, mode, diag);
      }
    }
  }
  DetectFigures d{Percentile(ms, 0.5), Percentile(ms, 0.99), visible ? double(found) / visible : 0};
  state.counters["p50_ms"] = d.p50;
  state.counters["p99_ms"] = d.p99;
  state.counters["detection_rate"] = d.rate;
  state.counters["visible_tags"] = visible;
  g_detect[mode == 0 ? "patches/" + std::to_string(opt.patch_size)
                     : "full/d" + std::to_string(mode)] = d;
}
BENCHMARK(BM_Detect)
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({0, 32})
    ->Args({0, 48})
    ->Args({0, 64})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

struct PoseFigures {
  std::string name;
  double ms_mean = 0, ms_p99 = 0, rms_pos = 0, rms_heading = 0, rate = 0;
  int flagged = 0;
};
std::vector<PoseFigures> g_pose;

// range(0): patch size (0 = full frame every frame), range(1): full-frame decimation.
void BM_LivePose(benchmark::State& state) {
  Run& run = GetRun();
  const int patch = static_cast<int>(state.range(0));
  const int dec = static_cast<int>(state.range(1));
  TrackerOptions topt;
  topt.patch_size = patch > 0 ? patch : 64;
  topt.full_frame_every = patch > 0 ? 30 : 1;
  topt.full_frame_decimation = dec;
  auto tracker = FiducialTracker::Create(*run.map, run.walls, *run.cam, topt);
  PoseFilterOptions fopt;
  fopt.T_cart_camera = run.T_cart_camera;
  fopt.odometry.wheel_diameter_m = run.geo.wheel_diameter_m;
  fopt.odometry.track_width_m = run.geo.track_width_m;
  PoseFigures fig;
  fig.name = patch > 0 ? "patch " + std::to_string(patch) + ", reacq d" + std::to_string(dec)
                       : "full frame d" + std::to_string(dec);
  for (auto _ : state) {
    PoseFilter filter(*run.map, fopt);
    (void)filter.Reset(run.truth[0],
                       Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.02 * 0.02).asDiagonal());
    std::vector<double> ms;
    double se = 0, sh = 0;
    int visible = 0, found = 0;
    fig.flagged = 0;
    TrackResult res;
    for (std::size_t f = 0; f < run.frames.size(); ++f) {
      if (f > 0) (void)filter.PredictWheels(run.wheels[f].first, run.wheels[f].second);
      const auto t0 = std::chrono::steady_clock::now();
      const Status st = tracker.value()->Track(run.frames[f].view(), filter.Prior(), &res);
      const FilterUpdateStats up = filter.Update(res.bearings);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!st.ok()) state.SkipWithError(st.ToString().c_str());
      fig.flagged += up.flags != 0 ? 1 : 0;
      const geom::SE2d& t = run.truth[f];
      const geom::SE2d& e = filter.pose();
      se += (e.translation() - t.translation()).squaredNorm();
      const double dh = geom::SE2d::WrapAngle(e.theta - t.theta);
      sh += dh * dh;
      for (int v : run.visible[f]) {
        ++visible;
        for (const auto& b : res.bearings) found += b.map_index == v ? 1 : 0;
      }
    }
    const double n = static_cast<double>(run.frames.size());
    fig.rms_pos = std::sqrt(se / n);
    fig.rms_heading = std::sqrt(sh / n);
    double sum = 0;
    for (double m : ms) sum += m;
    fig.ms_mean = sum / n;
    fig.ms_p99 = Percentile(ms, 0.99);
    fig.rate = visible ? double(found) / visible : 0;
  }
  state.counters["ms_per_frame"] = fig.ms_mean;
  state.counters["p99_ms"] = fig.ms_p99;
  state.counters["rms_pos_mm"] = fig.rms_pos * 1e3;
  state.counters["rms_heading_deg"] = fig.rms_heading * 180 / M_PI;
  state.counters["detection_rate"] = fig.rate;
  state.counters["flagged_frames"] = fig.flagged;
  g_pose.push_back(fig);
}
BENCHMARK(BM_LivePose)
    ->Args({32, 2})
    ->Args({48, 2})
    ->Args({64, 2})
    ->Args({96, 2})
    ->Args({0, 2})
    ->Args({0, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void WriteCurve(const std::filesystem::path& dir) {
  if (g_pose.empty()) return;
  double xmax = 1, ymax = 1;
  for (const auto& p : g_pose) {
    xmax = std::max(xmax, p.ms_mean * 1.15);
    ymax = std::max(ymax, p.rms_pos * 1e3 * 1.2);
  }
  std::ofstream svg(dir / "tracking_bench_curve.svg");
  const double W = 640, H = 420, L = 70, B = 60, T = 30, R = 30;
  auto X = [&](double v) { return L + v / xmax * (W - L - R); };
  auto Y = [&](double v) { return H - B - v / ymax * (H - B - T); };
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
      << "' font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' "
         "fill='white'/>\n<text x='"
      << L
      << "' y='18' font-size='13'>Live pose on gallery: RMS position error vs tracking "
         "time per frame</text>\n";
  svg << "<line x1='" << L << "' y1='" << H - B << "' x2='" << W - R << "' y2='" << H - B
      << "' stroke='black'/><line x1='" << L << "' y1='" << T << "' x2='" << L << "' y2='" << H - B
      << "' stroke='black'/>\n";
  for (int i = 0; i <= 5; ++i) {
    svg << "<text x='" << X(xmax * i / 5) - 10 << "' y='" << H - B + 16 << "'>"
        << std::round(xmax * i / 5 * 10) / 10 << "</text><text x='" << L - 40 << "' y='"
        << Y(ymax * i / 5) + 4 << "'>" << std::round(ymax * i / 5 * 10) / 10 << "</text>\n";
  }
  svg << "<text x='" << W / 2 - 60 << "' y='" << H - 15
      << "'>ms per frame (mean)</text>\n<text x='15' y='" << H / 2 << "' transform='rotate(-90 15 "
      << H / 2 << ")'>RMS position error (mm)</text>\n";
  std::string pts;
  for (const auto& p : g_pose) {
    if (p.name.rfind("patch", 0) == 0) {
      pts += std::to_string(X(p.ms_mean)) + "," + std::to_string(Y(p.rms_pos * 1e3)) + " ";
    }
  }
  svg << "<polyline fill='none' stroke='steelblue' points='" << pts << "'/>\n";
  for (const auto& p : g_pose) {
    const bool patch = p.name.rfind("patch", 0) == 0;
    svg << "<circle cx='" << X(p.ms_mean) << "' cy='" << Y(p.rms_pos * 1e3) << "' r='4' fill='"
        << (patch ? "steelblue" : "darkorange") << "'/><text x='" << X(p.ms_mean) + 6 << "' y='"
        << Y(p.rms_pos * 1e3) - 6 << "'>" << p.name << " ("
        << std::round(p.rms_heading * 18000 / M_PI) / 100 << " deg)</text>\n";
  }
  svg << "</svg>\n";
  std::ofstream js(dir / "tracking_bench_summary.json");
  js << "{\n  \"detect\": {";
  bool first = true;
  for (const auto& [k, d] : g_detect) {
    js << (first ? "" : ",") << "\n    \"" << k << "\": {\"p50_ms\": " << d.p50
       << ", \"p99_ms\": " << d.p99 << ", \"detection_rate\": " << d.rate << "}";
    first = false;
  }
  js << "\n  },\n  \"live_pose\": [";
  first = true;
  for (const auto& p : g_pose) {
    js << (first ? "" : ",") << "\n    {\"config\": \"" << p.name
       << "\", \"ms_mean\": " << p.ms_mean << ", \"ms_p99\": " << p.ms_p99
       << ", \"rms_pos_m\": " << p.rms_pos << ", \"rms_heading_rad\": " << p.rms_heading
       << ", \"detection_rate\": " << p.rate << ", \"flagged_frames\": " << p.flagged << "}";
    first = false;
  }
  js << "\n  ]\n}\n";
}

}  // namespace

// Corner accuracy against the truth: every detection of a truly visible tag, its four corners
// against their projections from the true pose, binned by the tag's footprint. `live`: the
// cart's tracker (rectified patches from a prior 2 cm / 0.5 degree off, edge refinement on);
// `offline`: soi track's settings (full frame at decimation 1, no edge refinement). Bias: the
// mean signed error along the centre-to-corner direction (negative: corners pulled inward).
struct CornerBin {
  double lo = 0, hi = 0;
  int n = 0;
  double se = 0, bias = 0;
};
std::map<std::string, std::vector<CornerBin>> g_corners;

void BM_CornerAccuracy(benchmark::State& state) {
  Run& run = GetRun();
  const bool offline = state.range(0) == 1;
  TrackerOptions opt = offline ? soi::track::OfflineTrackOptions().Tracker() : TrackerOptions();
  auto tracker = FiducialTracker::Create(*run.map, run.walls, *run.cam, opt);
  if (!tracker.ok()) {
    state.SkipWithError(tracker.status().ToString().c_str());
    return;
  }
  std::vector<CornerBin> bins;
  for (const auto& [lo, hi] :
       std::vector<std::pair<double, double>>{{12, 20}, {20, 30}, {30, 45}, {45, 70}, {70, 1e9}})
    bins.push_back({lo, hi});
  std::mt19937_64 rng(13);
  std::normal_distribution<double> n(0, 1);
  TrackResult res;
  for (auto _ : state) {
    for (CornerBin& b : bins) b.n = 0, b.se = b.bias = 0;
    for (std::size_t f = 0; f < run.frames.size(); ++f) {
      if (offline) {
        (void)tracker.value()->DetectFullFrame(run.frames[f].view(), 1.0, &res);
      } else {
        geom::SE2d p = run.truth[f];
        p.x += 0.02 * n(rng);
        p.y += 0.02 * n(rng);
        p.theta += 0.0087 * n(rng);
        const PosePrior prior{geom::LiftToSE3(p, 0.0) * run.T_cart_camera, 0.03, 0.01};
        (void)tracker.value()->TrackPredicted(run.frames[f].view(), prior, &res);
      }
      for (std::size_t d = 0; d < res.detections.size() && d < res.bearings.size(); ++d) {
        const int v = res.bearings[d].map_index;
        const auto it = std::find(run.visible[f].begin(), run.visible[f].end(), v);
        if (it == run.visible[f].end()) continue;
        const Run::TagTruth& t =
            run.visible_truth[f][static_cast<std::size_t>(it - run.visible[f].begin())];
        CornerBin* bin = nullptr;
        for (CornerBin& b : bins) {
          if (t.footprint_px >= b.lo && t.footprint_px < b.hi) bin = &b;
        }
        if (bin == nullptr) continue;
        for (std::size_t k = 0; k < 4; ++k) {
          const geom::Vec2d got(res.detections[d].corners[2 * k],
                                res.detections[d].corners[2 * k + 1]);
          const geom::Vec2d e = got - t.corners[k];
          const geom::Vec2d out = (t.corners[k] - t.centre).normalized();
          ++bin->n;
          bin->se += e.squaredNorm();
          bin->bias += e.dot(out);
        }
      }
    }
  }
  int total = 0;
  for (const CornerBin& b : bins) total += b.n;
  state.counters["corners"] = total;
  g_corners[std::string(offline ? "offline" : "live") + "/" + std::to_string(kSize)] = bins;
}
BENCHMARK(BM_CornerAccuracy)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond);

void PrintCorners() {
  if (g_corners.empty()) return;
  std::printf(
      "\nCorner error against the true projections, by tag footprint (px RMS per corner; "
      "bias along the centre-to-corner direction, px):\n");
  for (const auto& [name, bins] : g_corners) {
    std::printf("  %-14s", name.c_str());
    for (const CornerBin& b : bins) {
      if (b.n == 0) continue;
      std::printf("  [%g, %s) px: %d corners, RMS %.3f, bias %+.3f;", b.lo,
                  b.hi > 1e8 ? "inf" : std::to_string(static_cast<int>(b.hi)).c_str(), b.n,
                  std::sqrt(b.se / b.n), b.bias / b.n);
    }
    std::printf("\n");
  }
}

int main(int argc, char** argv) {
  const std::filesystem::path out = soi::bench::BenchOutDir(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (g_detect.count("full/d1")) {
    const DetectFigures& base = g_detect["full/d1"];
    std::printf("\nDetection, ms per frame (p50 / p99) and rate of visible tags >= 12 px:\n");
    for (const auto& [k, d] : g_detect) {
      std::printf("  %-12s %7.2f / %7.2f ms  rate %.4f  speed-up vs full/d1 (p50) %.1fx\n",
                  k.c_str(), d.p50, d.p99, d.rate, base.p50 / std::max(1e-9, d.p50));
    }
  }
  if (!g_pose.empty()) {
    std::printf("\nLive pose against truth (goal: RMS <= 30 mm, <= 0.5 deg):\n");
    for (const auto& p : g_pose) {
      std::printf(
          "  %-20s %7.2f ms/frame (p99 %7.2f)  RMS %6.1f mm %6.3f deg  rate %.3f  "
          "flagged %d\n",
          p.name.c_str(), p.ms_mean, p.ms_p99, p.rms_pos * 1e3, p.rms_heading * 180 / M_PI, p.rate,
          p.flagged);
    }
    WriteCurve(out);
    std::printf("curve: %s\n", (out / "tracking_bench_curve.svg").string().c_str());
  }
  PrintCorners();
  return 0;
}
