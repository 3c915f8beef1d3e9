// Speed of the simulator's ray-traced camera: a 1024 x 1024 paraboloidal catadioptric frame of
// the built-in gallery at 1 sample per pixel on 2 threads (goal: at most 150 ms). Baselines in
// the same run: unprojecting every pixel only, and primary rays only (depth + ids, no shading).
// Prints ms per frame and the ratios to the baselines. CPU times are those of the whole process
// (every worker thread), so on a loaded machine they show the work when wall times cannot.
// BM_ShadedSmallFrame (256 x 256, 1 thread) is the one to count instructions of, e.g. under
// valgrind --tool=callgrind with --benchmark_filter=Small: counts do not depend on the load.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace {

using soi::sim::RenderOptions;

struct Fixture {
  std::unique_ptr<soi::camera::CameraModel> camera;
  std::unique_ptr<soi::camera::CameraModel> small;
  std::unique_ptr<soi::sim::SceneRenderer> renderer;
  soi::geom::SE3d pose;
};

Fixture& Get() {
  static Fixture f = [] {
    Fixture x;
    auto cam = soi::camera::CreateCameraModel(
        {"paraboloid", 1, 1024, 1024, {{"focal_radius", 512}, {"cx", 511.5}, {"cy", 511.5}}});
    if (!cam.ok()) std::abort();
    x.camera = std::move(cam.value());
    auto small = soi::camera::CreateCameraModel(
        {"paraboloid", 1, 256, 256, {{"focal_radius", 128}, {"cx", 127.5}, {"cy", 127.5}}});
    if (!small.ok()) std::abort();
    x.small = std::move(small.value());
    auto s = soi::scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.status().ToString().c_str());
      std::abort();
    }
    auto r = soi::sim::SceneRenderer::Create(*s);
    if (!r.ok()) std::abort();
    x.renderer = std::move(r.value());
    // In the hall, looking at the plaque, the column, the pedestals and the cabinet doorway.
    x.pose = soi::geom::SE3d::Translation({4.2, 2.0, 1.6});
    return x;
  }();
  return f;
}

void BM_UnprojectOnly(benchmark::State& state) {
  Fixture& f = Get();
  soi::camera::Ray ray;
  for (auto _ : state) {
    double sum = 0;
    for (int y = 0; y < 1024; ++y) {
      for (int x = 0; x < 1024; ++x) {
        if (f.camera->Unproject({x, y}, &ray)) sum += ray.direction.z();
      }
    }
    benchmark::DoNotOptimize(sum);
  }
}

void Render(benchmark::State& state, bool shade, int spp, bool small = false) {
  Fixture& f = Get();
  const soi::camera::CameraModel& camera = small ? *f.small : *f.camera;
  RenderOptions opt;
  opt.threads = static_cast<int>(state.range(0));
  opt.shade = shade;
  opt.samples_per_pixel = spp;
  soi::sim::RenderedFrame frame;
  for (auto _ : state) {
    if (!f.renderer->Render(camera, f.pose, opt, &frame).ok()) state.SkipWithError("render");
    benchmark::DoNotOptimize(frame.rgb.data());
  }
}

void BM_PrimaryRaysOnly(benchmark::State& state) {
  Render(state, false, 1);
}
void BM_ShadedFrame(benchmark::State& state) {
  Render(state, true, 1);
}
void BM_ShadedFrame4spp(benchmark::State& state) {
  Render(state, true, 4);
}
void BM_ShadedSmallFrame(benchmark::State& state) {
  Render(state, true, 1, true);
}

BENCHMARK(BM_UnprojectOnly)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PrimaryRaysOnly)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_ShadedFrame)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_ShadedFrame4spp)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_ShadedSmallFrame)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// Console output plus the figures: ms per frame and ratios to the baselines.
class FigureReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      if (r.run_type == Run::RT_Iteration && r.iterations > 0) {
        ms_[r.benchmark_name()] = r.GetAdjustedRealTime();  // in the benchmark's unit (ms)
        cpu_ms_[r.benchmark_name()] = r.GetAdjustedCPUTime();
      }
    }
  }
  void Print() const {
    // Runs by name without the "/process_time/real_time" suffixes.
    auto find = [](const std::map<std::string, double>& m, const std::string& k) {
      for (const auto& [name, v] : m) {
        if (name.rfind(k + "/", 0) == 0) return v;
      }
      return 0.0;
    };
    auto at = [&](const std::string& k) { return find(ms_, k); };
    auto cpu = [&](const std::string& k) { return find(cpu_ms_, k); };
    const double unproject = at("BM_UnprojectOnly");
    const double primary = at("BM_PrimaryRaysOnly/2");
    const double shaded1 = at("BM_ShadedFrame/1");
    const double shaded2 = at("BM_ShadedFrame/2");
    std::printf("\nfigures (1024x1024 paraboloid frame of gallery, 1 spp):\n");
    std::printf("  unproject every pixel (1 thread): %8.2f ms\n", unproject);
    std::printf("  primary rays only (2 threads):    %8.2f ms  (CPU %.2f ms)\n", primary,
                cpu("BM_PrimaryRaysOnly/2"));
    std::printf("  shaded frame (1 thread):          %8.2f ms  (CPU %.2f ms)\n", shaded1,
                cpu("BM_ShadedFrame/1"));
    std::printf("  shaded frame (2 threads):         %8.2f ms  (CPU %.2f ms; goal <= 150 ms)\n",
                shaded2, cpu("BM_ShadedFrame/2"));
    // On a machine shared with other jobs wall time overstates the cost; the CPU time (every
    // thread of the process) is the frame's whole work.
    const double work = cpu("BM_ShadedFrame/1");
    if (work > 0) {
      std::printf("  shaded frame work / 2 cores:      %8.2f ms\n", work / 2);
    }
    if (primary > 0 && unproject > 0) {
      std::printf("  shaded / primary-only:            %8.2f\n", shaded2 / primary);
      std::printf("  shaded / unproject-only:          %8.2f\n", shaded2 / unproject);
      std::printf("  2-thread speed-up:                %8.2f\n", shaded1 / shaded2);
    }
  }

 private:
  std::map<std::string, double> ms_;
  std::map<std::string, double> cpu_ms_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  FigureReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.Print();
  benchmark::Shutdown();
  return 0;
}
