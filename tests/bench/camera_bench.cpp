// Camera model throughput (points/s), reflection-solve accuracy against time, and remap
// tables. Prints, after Google Benchmark's table, each figure as a ratio to the ideal
// paraboloid's Project measured in the same run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "camera_specs.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/paraboloid_nontelecentric.hpp"
#include "soi/common/camera/reprojection.hpp"

namespace {

using soi::camera::CameraModel;
using soi::camera::CameraSpec;

// The test cameras (tests/support/camera_specs.hpp), by model name.
CameraSpec Spec(const std::string& model) {
  for (const CameraSpec& spec : soi::camera::testing::AllSpecs()) {
    if (spec.model == model) return spec;
  }
  std::fprintf(stderr, "camera_bench: no test camera for model '%s'\n", model.c_str());
  std::abort();
}

const char* const kModels[] = {"paraboloid", "paraboloid_nontelecentric", "mei", "pinhole_radtan"};

std::unique_ptr<CameraModel> Make(const std::string& model) {
  return std::move(soi::camera::CreateCameraModel(Spec(model))).value();
}

// Valid pixels on a grid and the points 5 m along their rays.
struct Samples {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> points;
};

Samples MakeSamples(const CameraModel& cam) {
  Samples s;
  for (int v = 4; v < cam.height(); v += 16) {
    for (int u = 4; u < cam.width(); u += 16) {
      soi::camera::Ray ray;
      if (!cam.Unproject(Eigen::Vector2d(u, v), &ray)) continue;
      s.pixels.emplace_back(u, v);
      s.points.push_back(ray.origin + 5.0 * ray.direction);
    }
  }
  return s;
}

void BM_Project(benchmark::State& state, const char* model) {
  auto cam = Make(model);
  const Samples s = MakeSamples(*cam);
  for (auto _ : state) {
    for (const auto& p : s.points) {
      Eigen::Vector2d px;
      benchmark::DoNotOptimize(cam->Project(p, &px));
      benchmark::DoNotOptimize(px);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.points.size()));
}

void BM_Unproject(benchmark::State& state, const char* model) {
  auto cam = Make(model);
  const Samples s = MakeSamples(*cam);
  for (auto _ : state) {
    for (const auto& px : s.pixels) {
      soi::camera::Ray ray;
      benchmark::DoNotOptimize(cam->Unproject(px, &ray));
      benchmark::DoNotOptimize(ray);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.pixels.size()));
}

void BM_ProjectJacobian(benchmark::State& state, const char* model) {
  auto cam = Make(model);
  const Samples s = MakeSamples(*cam);
  std::vector<double> jk(std::size_t{2} * cam->NumParameters());
  for (auto _ : state) {
    for (const auto& p : s.points) {
      Eigen::Vector2d px;
      soi::camera::RowJacobian23 jp;
      benchmark::DoNotOptimize(cam->ProjectJacobian(p, &px, &jp, jk.data()));
      benchmark::DoNotOptimize(jp);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.points.size()));
}

// Accuracy knob of the non-central model: the reflection solve's iteration cap. Reports the
// worst pixel -> ray -> pixel error over the grid at that cap.
void BM_NonTelecentricIterations(benchmark::State& state) {
  using M = soi::camera::ParaboloidNonTelecentricModel;
  auto cam = Make("paraboloid_nontelecentric");
  const Samples s = MakeSamples(*cam);
  soi::camera::ReflectionSolverOptions opt;
  opt.max_iterations = static_cast<int>(state.range(0));
  const double* k = cam->Parameters().data();
  double worst = 0;
  int failed = 0;
  for (size_t i = 0; i < s.points.size(); ++i) {
    double px[2];
    if (!M::Project(k, s.points[i].data(), px, opt)) {
      ++failed;
      continue;
    }
    worst = std::max(worst, std::hypot(px[0] - s.pixels[i].x(), px[1] - s.pixels[i].y()));
  }
  for (auto _ : state) {
    for (const auto& p : s.points) {
      double px[2];
      benchmark::DoNotOptimize(M::Project(k, p.data(), px, opt));
      benchmark::DoNotOptimize(px);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.points.size()));
  state.counters["max_px_error"] = worst;
  state.counters["failed"] = failed;
}
BENCHMARK(BM_NonTelecentricIterations)->Arg(1)->Arg(2)->Arg(3)->Arg(4)->Arg(6)->Arg(60);

void BM_BuildRemapTable(benchmark::State& state, const char* model) {
  auto cam = Make(model);
  auto view = soi::camera::TargetView::Equirectangular(1024, 1024, -90, 10);
  for (auto _ : state) {
    auto table = soi::camera::BuildRemapTable(*cam, *view);
    benchmark::DoNotOptimize(table.map.data);
  }
  state.SetItemsProcessed(state.iterations() * 1024 * 1024);
}

void BM_ApplyRemap(benchmark::State& state, bool fixed_point) {
  auto cam = Make("paraboloid");
  auto view = soi::camera::TargetView::Equirectangular(1024, 1024, -90, 10);
  const auto table = soi::camera::BuildRemapTable(*cam, *view);
  cv::Mat src(1024, 1024, CV_8UC3);
  cv::randu(src, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::Mat map1, map2, out;
  cv::convertMaps(table.map, cv::noArray(), map1, map2, CV_16SC2);
  for (auto _ : state) {
    if (fixed_point) {
      cv::remap(src, out, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    } else {
      out = soi::camera::ApplyRemap(src, table);
    }
    benchmark::DoNotOptimize(out.data);
  }
  state.SetItemsProcessed(state.iterations() * 1024 * 1024);
}

// Collects items/s for the ratio table printed at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const auto it = r.counters.find("items_per_second");
      if (it != r.counters.end()) {
        names_.push_back(r.benchmark_name());
        rate_[r.benchmark_name()] = it->second.value;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    const auto base = rate_.find("BM_Project/paraboloid");
    if (base == rate_.end()) return;
    std::printf("\nThroughput relative to BM_Project/paraboloid (%.3g points/s):\n", base->second);
    for (const std::string& n : names_) {
      std::printf("  %-48s %10.3g items/s  %8.4f x\n", n.c_str(), rate_[n],
                  rate_[n] / base->second);
    }
  }

 private:
  std::vector<std::string> names_;
  std::map<std::string, double> rate_;
};

}  // namespace

int main(int argc, char** argv) {
  for (const char* m : kModels) {
    benchmark::RegisterBenchmark((std::string("BM_Project/") + m).c_str(), BM_Project, m);
  }
  for (const char* m : kModels) {
    benchmark::RegisterBenchmark((std::string("BM_Unproject/") + m).c_str(), BM_Unproject, m);
  }
  for (const char* m : kModels) {
    benchmark::RegisterBenchmark((std::string("BM_ProjectJacobian/") + m).c_str(),
                                 BM_ProjectJacobian, m);
  }
  for (const char* m : {"paraboloid", "paraboloid_nontelecentric"}) {
    benchmark::RegisterBenchmark((std::string("BM_BuildRemapTable1024/") + m).c_str(),
                                 BM_BuildRemapTable, m)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RegisterBenchmark("BM_ApplyRemap1024/float_map", BM_ApplyRemap, false)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_ApplyRemap1024/fixed_point", BM_ApplyRemap, true)
      ->Unit(benchmark::kMillisecond);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
