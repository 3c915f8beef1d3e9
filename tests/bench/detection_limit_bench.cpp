// The detector's real limit: the smallest tag, in pixels, that the live tracker (rectified
// patches around predicted tags, the cart's settings) and the offline tracker (`soi track`: the
// whole frame at decimation 1, no edge refinement) find, with their corner noise, on frames the
// simulator renders of the `corridor` scene (its two end tags face along it, so walking it
// sweeps their size from a few pixels to fifty; the side tags add oblique views). The camera is
// the ideal paraboloid at 512 and 1024 px. Truth scores only: a tag counts as visible when the
// predictor places it in the image from the true pose and the renderer's id buffer shows it at
// its projected centre; its corners are scored against their true projections.
//
// Prints per tracker and camera size the detection rate and the corner RMS by footprint (the
// shortest projected edge), and the smallest footprint from which every bin is found at least
// 95 % of the time: the planner's `min_footprint_px` (host/planning) comes from this figure.
// Writes detection_limit.svg (rate against footprint) beside --benchmark_out.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench_out_dir.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/fiducial/visibility.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/report/html.hpp"
#include "soi/host/track/offline_tracker.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace {

using namespace soi;
using namespace soi::fiducial;

// Footprint bins, px: [edge[i], edge[i + 1]).
const std::vector<double> kEdges = {3, 5, 6, 7, 8, 9, 10, 11, 12, 14, 17, 20, 25, 30, 40, 60};

struct Sample {
  double footprint_px;
  std::array<geom::Vec2d, 4> corners;  // true projections, the detector's order
  int map_index;
};

struct Frames {
  std::unique_ptr<camera::CameraModel> cam;
  std::vector<image::Image> gray;
  std::vector<geom::SE3d> poses;             // true T_world_camera
  std::vector<std::vector<Sample>> visible;  // per frame
};

struct Bin {
  int visible = 0, found = 0, corners = 0;
  double se = 0;
};
struct Curve {
  std::vector<Bin> bins = std::vector<Bin>(kEdges.size() - 1);
};
std::map<std::string, Curve> g_curves;

const scene::Scene& Corridor() {
  static const scene::Scene s = [] {
    auto r = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/corridor.yaml");
    if (!r.ok()) {
      std::fprintf(stderr, "%s\n", r.status().ToString().c_str());
      std::exit(1);
    }
    return *r;
  }();
  return s;
}

const FiducialMap& Map() {
  static const FiducialMap m = *FiducialMap::FromScene(Corridor());
  return m;
}

// The walk for one camera size, rendered once.
const Frames& FramesAt(int size) {
  static std::map<int, Frames> cache;
  auto it = cache.find(size);
  if (it != cache.end()) return it->second;
  Frames& f = cache[size];
  const double c = 0.5 * (size - 1);
  f.cam = std::move(
      camera::CreateCameraModel(
          {"paraboloid", 1, size, size, {{"focal_radius", 0.5 * size}, {"cx", c}, {"cy", c}}})
          .value());
  auto renderer = sim::SceneRenderer::Create(Corridor());
  if (!renderer.ok()) std::exit(1);
  VisibilityOptions vo;
  vo.min_footprint_px = kEdges.front();
  vo.max_range_m = 50;
  const VisibilityPredictor pred(Map(), scene::FloorPlan(Corridor()).walls(), *f.cam, vo);
  sim::RenderOptions opt;
  opt.samples_per_pixel = 2;
  opt.read_noise = 0.004;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> heading(-M_PI, M_PI);
  std::vector<PredictedTag> tags;
  int k = 0;
  for (double x = 0.7; x < 11.35; x += 0.22) {
    for (double y : {0.65, 1.15}) {
      const geom::SE3d pose = geom::LiftToSE3(geom::SE2d{x, y, heading(rng)}, 1.6);
      sim::RenderedFrame rf;
      opt.seed = static_cast<std::uint64_t>(++k);
      if (!(*renderer)->Render(*f.cam, pose, opt, &rf).ok()) std::exit(1);
      image::Image gray(size, size, image::PixelFormat::kGray8);
      for (int r = 0; r < size; ++r) {
        const std::uint8_t* src = rf.rgb.row(r);
        std::uint8_t* dst = gray.row(r);
        for (int q = 0; q < size; ++q) {
          const std::uint8_t* px = src + std::ptrdiff_t{3} * q;
          dst[q] = static_cast<std::uint8_t>((px[0] + px[1] + px[2]) / 3);
        }
      }
      pred.Predict(pose, &tags);
      std::vector<Sample> vis;
      for (const PredictedTag& t : tags) {
        const sim::SurfaceId id = rf.IdAt(static_cast<int>(std::lround(t.centre_px.x())),
                                          static_cast<int>(std::lround(t.centre_px.y())));
        if (id.kind != sim::SurfaceKind::kFiducial || static_cast<int>(id.index) != t.map_index)
          continue;
        vis.push_back({t.footprint_px, t.corners, t.map_index});
      }
      f.gray.push_back(std::move(gray));
      f.poses.push_back(pose);
      f.visible.push_back(std::move(vis));
    }
  }
  return f;
}

void BM_DetectionLimit(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  const bool offline = state.range(1) == 1;
  const Frames& frames = FramesAt(size);
  const TrackerOptions opt = offline ? track::OfflineTrackOptions().Tracker() : TrackerOptions();
  auto tracker =
      FiducialTracker::Create(Map(), scene::FloorPlan(Corridor()).walls(), *frames.cam, opt);
  if (!tracker.ok()) {
    state.SkipWithError(tracker.status().ToString().c_str());
    return;
  }
  Curve curve;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0, 1);
  TrackResult res;
  for (auto _ : state) {
    curve = Curve();
    for (std::size_t i = 0; i < frames.gray.size(); ++i) {
      if (offline) {
        (void)(*tracker)->DetectFullFrame(frames.gray[i].view(), 1.0, &res);
      } else {
        // A prior as good as the live filter's: 2 cm and 0.5 degree off.
        geom::SE2d p = geom::ProjectToSE2(frames.poses[i]);
        p.x += 0.02 * n(rng);
        p.y += 0.02 * n(rng);
        p.theta += 0.0087 * n(rng);
        (void)(*tracker)->TrackPredicted(frames.gray[i].view(),
                                         {geom::LiftToSE3(p, 1.6), 0.03, 0.01}, &res);
      }
      for (const Sample& s : frames.visible[i]) {
        const auto bin = std::upper_bound(kEdges.begin(), kEdges.end(), s.footprint_px);
        if (bin == kEdges.begin() || bin == kEdges.end()) continue;
        Bin& b = curve.bins[static_cast<std::size_t>(bin - kEdges.begin() - 1)];
        ++b.visible;
        for (std::size_t d = 0; d < res.bearings.size(); ++d) {
          if (res.bearings[d].map_index != s.map_index) continue;
          ++b.found;
          for (std::size_t c = 0; c < 4; ++c) {
            const geom::Vec2d got(res.detections[d].corners[2 * c],
                                  res.detections[d].corners[2 * c + 1]);
            b.se += (got - s.corners[c]).squaredNorm();
            ++b.corners;
          }
          break;
        }
      }
    }
  }
  int visible = 0, found = 0;
  for (const Bin& b : curve.bins) visible += b.visible, found += b.found;
  state.counters["visible"] = visible;
  state.counters["found"] = found;
  g_curves[std::string(offline ? "offline" : "live") + "/" + std::to_string(size)] = curve;
}
BENCHMARK(BM_DetectionLimit)
    ->Args({512, 0})
    ->Args({512, 1})
    ->Args({1024, 0})
    ->Args({1024, 1})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

// The smallest footprint from which every bin with samples finds at least `rate`.
double SmallestDetectable(const Curve& c, double rate) {
  double limit = kEdges.back();
  for (std::size_t i = c.bins.size(); i-- > 0;) {
    const Bin& b = c.bins[i];
    if (b.visible < 4) continue;
    if (static_cast<double>(b.found) / b.visible < rate) break;
    limit = kEdges[i];
  }
  return limit;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path out = soi::bench::BenchOutDir(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (g_curves.empty()) return 0;
  std::printf("\nDetection by footprint (shortest projected edge), corridor walk:\n");
  std::vector<report::PlotSeries> series;
  const char* colours[] = {"#4a7bd0", "#d04a4a", "#2f9e44", "#b07d12"};
  int k = 0;
  for (const auto& [name, c] : g_curves) {
    std::printf("  %-13s", name.c_str());
    report::PlotSeries s;
    s.name = name;
    s.colour = colours[k++ % 4];
    for (std::size_t i = 0; i < c.bins.size(); ++i) {
      const Bin& b = c.bins[i];
      if (b.visible == 0) continue;
      const double rate = static_cast<double>(b.found) / b.visible;
      std::printf(" [%g,%g): %d/%d", kEdges[i], kEdges[i + 1], b.found, b.visible);
      if (b.corners > 0) std::printf(" %.2f px", std::sqrt(b.se / b.corners));
      std::printf(";");
      s.x.push_back(0.5 * (kEdges[i] + kEdges[i + 1]));
      s.y.push_back(rate);
    }
    std::printf("\n    smallest footprint found >= 95 %% of the time from there up: %g px\n",
                SmallestDetectable(c, 0.95));
    series.push_back(std::move(s));
  }
  const Status st = report::WriteTextFile(
      out / "detection_limit.svg",
      report::LinePlotSvg(series, "Tags found against their size, corridor walk",
                          "footprint (shortest projected edge, px)", "fraction found"));
  std::printf("plot: %s (%s)\n", (out / "detection_limit.svg").string().c_str(),
              st.ok() ? "written" : st.ToString().c_str());
  return 0;
}
