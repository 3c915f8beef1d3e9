// Reconstruction speed: an omnidirectional novel view by the proxy warp (three images warped
// and blended, NovelViewRenderer on 2 threads) at 1024 x 1024 (goal: 60 fps or more) and
// 512 x 512 (goal: 200 fps or more), beside a baseline measured in the same process at the same
// size: three cv::remap calls with precomputed maps plus a weighted blend (OpenCV on 2 threads),
// the least any reconstruction from three images costs. The viewpoint moves every frame.
//
//   render_speed_bench [--frames N] [--rounds R] [--out DIR]
// Ours and the baseline alternate for R rounds of N frames each (so load from other processes
// hits both alike); prints the medians of ms per frame, fps and the ratio to the baseline;
// writes DIR/render_speed.json. The CPU time of all threads per frame is reported beside the
// wall time (with its ratio), the steadier figure where other work shares the machine.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "bench_out_dir.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace {

using namespace soi;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// CPU seconds of the whole process (every thread): on a machine shared with other work the
// wall time varies with their load, the CPU time much less.
double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Timing {
  double wall = 0, cpu = 0;  // seconds per frame
};

}  // namespace

int main(int argc, char** argv) {
  int frames = 60;
  int rounds = 5;
  std::filesystem::path out_dir = soi::bench::DefaultOutDir();
  CLI::App app{"render speed against three cv::remap calls"};
  app.add_option("--frames", frames, "frames timed per round");
  app.add_option("--rounds", rounds, "rounds (medians reported)");
  app.add_option("--out", out_dir, "output folder");
  CLI11_PARSE(app, argc, argv);
  if (frames < 1 || rounds < 1) return 2;
  std::filesystem::create_directories(out_dir);
  cv::setNumThreads(2);
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  if (!scene.ok()) return 1;
  auto sim = sim::SceneRenderer::Create(*scene);
  auto proxy = render::ProxyGeometry::Build(*scene->proxy);
  if (!sim.ok() || !proxy.ok()) return 1;
  nlohmann::json report;
  report["threads"] = 2;
  report["frames"] = frames;
  bool all_met = true;
  for (const auto& [size, goal_fps] : {std::pair<int, double>{1024, 60.0}, {512, 200.0}}) {
    auto cam = camera::CreateCameraModel(
        {"paraboloid",
         1,
         size,
         size,
         {{"focal_radius", size / 2.0}, {"cx", (size - 1) / 2.0}, {"cy", (size - 1) / 2.0}}});
    if (!cam.ok()) return 1;
    // Three captures 20 cm apart in the hall, the viewer near their centroid.
    render::MemorySource source((*cam)->Clone());
    const geom::Vec2d at[3] = {{4.0, 2.0}, {4.2, 2.0}, {4.1, 2.17}};
    sim::RenderOptions so;
    so.threads = 2;
    for (int k = 0; k < 3; ++k) {
      sim::RenderedFrame f;
      const geom::SE3d T = geom::SE3d::Translation({at[k].x(), at[k].y(), 1.6});
      if (!(*sim)->Render(**cam, T, so, &f).ok()) return 1;
      if (!source.Add(k, T, std::make_shared<const image::Image>(std::move(f.rgb))).ok()) return 1;
    }
    auto renderer = render::NovelViewRenderer::Create(source, &*proxy);
    if (!renderer.ok()) return 1;
    const auto viewpoint = [&](int i) {
      const double s = 0.01 * (i % 10);
      return geom::SE3d::Translation({4.07 + s, 2.05 + 0.5 * s, 1.6});
    };
    image::Image out;
    render::RenderInfo info;
    // Warm-up: first-touch allocations of the output and the pool's scratch.
    if (!(*renderer)
             ->Render({cam->get(), viewpoint(0)}, render::Method::kProxy, &out, &info)
             .ok()) {
      return 1;
    }
    // Baseline: maps precomputed once (from the proxy warp of the first viewpoint), then three
    // remaps and a blend per frame.
    std::vector<render::View> sources;
    for (const render::SourceNode& n : source.nodes())
      sources.push_back({cam->get(), n.T_world_camera});
    const std::vector<render::WarpField> fields =
        render::ComputeWarpFields(*proxy, {cam->get(), viewpoint(0)}, sources, {});
    cv::Mat mx[3], my[3], src[3], warped[3], blend;
    for (int k = 0; k < 3; ++k) {
      mx[k] = cv::Mat(size, size, CV_32FC1, const_cast<float*>(fields[k].map_x.data())).clone();
      my[k] = cv::Mat(size, size, CV_32FC1, const_cast<float*>(fields[k].map_y.data())).clone();
      src[k] = source.Get(k)->AsMat();
    }
    const auto run_ours = [&]() -> Timing {
      const auto t0 = Clock::now();
      const double c0 = CpuSeconds();
      for (int i = 0; i < frames; ++i) {
        if (!(*renderer)
                 ->Render({cam->get(), viewpoint(i)}, render::Method::kProxy, &out, &info)
                 .ok()) {
          return {-1, -1};
        }
      }
      return {Seconds(t0, Clock::now()) / frames, (CpuSeconds() - c0) / frames};
    };
    const auto run_base = [&]() -> Timing {
      const auto t1 = Clock::now();
      const double c1 = CpuSeconds();
      for (int i = 0; i < frames; ++i) {
        for (int k = 0; k < 3; ++k) {
          cv::remap(src[k], warped[k], mx[k], my[k], cv::INTER_LINEAR, cv::BORDER_CONSTANT);
        }
        cv::addWeighted(warped[0], 0.4, warped[1], 0.3, 0.0, blend);
        cv::addWeighted(blend, 1.0, warped[2], 0.3, 0.0, blend);
      }
      return {Seconds(t1, Clock::now()) / frames, (CpuSeconds() - c1) / frames};
    };
    std::vector<double> ours_t, base_t, ratio_t, ours_c, base_c, ratio_c;
    for (int r = 0; r < rounds; ++r) {
      const Timing o = run_ours();
      if (o.wall < 0) return 1;
      const Timing b = run_base();
      ours_t.push_back(o.wall);
      base_t.push_back(b.wall);
      ratio_t.push_back(o.wall / b.wall);
      ours_c.push_back(o.cpu);
      base_c.push_back(b.cpu);
      ratio_c.push_back(o.cpu / b.cpu);
    }
    const auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    const double ours = median(ours_t), base = median(base_t), ratio = median(ratio_t);
    const double ours_cpu = median(ours_c), base_cpu = median(base_c), ratio_cpu = median(ratio_c);
    const bool met = 1.0 / ours >= goal_fps;
    all_met = all_met && met;
    std::printf(
        "%4dx%-4d omni, proxy warp: %7.2f ms/frame (%6.1f fps, goal %.0f: %s); baseline 3 x "
        "cv::remap + blend: %6.2f ms (%6.1f fps); ours / baseline = %.2f x the time; %zu "
        "rays traced per frame (silhouette pixels and probes)\n",
        size, size, ours * 1e3, 1.0 / ours, goal_fps, met ? "met" : "NOT met", base * 1e3,
        1.0 / base, ratio, info.refined_pixels);
    std::printf(
        "          CPU time (all threads): ours %.2f ms/frame, baseline %.2f ms; ours / baseline "
        "= %.2f x\n",
        ours_cpu * 1e3, base_cpu * 1e3, ratio_cpu);
    report[std::to_string(size)] = {{"ms_per_frame", ours * 1e3},
                                    {"fps", 1.0 / ours},
                                    {"goal_fps", goal_fps},
                                    {"goal_met", met},
                                    {"baseline_ms_per_frame", base * 1e3},
                                    {"baseline_fps", 1.0 / base},
                                    {"time_ratio_to_baseline", ratio},
                                    {"cpu_ms_per_frame", ours_cpu * 1e3},
                                    {"baseline_cpu_ms_per_frame", base_cpu * 1e3},
                                    {"cpu_ratio_to_baseline", ratio_cpu},
                                    {"rounds", rounds},
                                    {"refined_pixels", info.refined_pixels}};
  }
  report["all_goals_met"] = all_met;
  std::ofstream(out_dir / "render_speed.json") << report.dump(2) << "\n";
  std::printf("wrote %s\n", (out_dir / "render_speed.json").string().c_str());
  return 0;
}
