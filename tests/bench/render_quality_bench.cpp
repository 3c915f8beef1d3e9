// Reconstruction quality (vis2002 section 9's comparison) on the built-in gallery: the
// simulator's ray tracer captures a dense zigzag of omnidirectional images over the hall at
// eye height; novel views are reconstructed by nearest image, blending without warping and the
// proxy warp, and compared with the simulator's true image at the same viewpoint (PSNR, SSIM)
// at triangle centroids (the farthest points from every capture: the worst case) and along the
// scene's walk path. Goal: the proxy warp at least 2 dB above blending without warping.
//
//   render_quality_bench [--spacing M] [--size PX] [--centroids N] [--out DIR]
// Prints the figures and writes DIR/render_quality.json and comparison PNGs (truth, nearest,
// blend, proxy side by side).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench_out_dir.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace {

using namespace soi;

constexpr double kEyeHeight = 1.6;
const render::Method kMethods[3] = {render::Method::kNearest, render::Method::kBlend,
                                    render::Method::kProxy};

struct Stats {
  std::vector<double> psnr[3], ssim[3];
};

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

image::Image SideBySide(const std::vector<const image::Image*>& row) {
  const int w = row[0]->width(), h = row[0]->height();
  image::Image out(w * static_cast<int>(row.size()), h, image::PixelFormat::kRgb8);
  for (std::size_t k = 0; k < row.size(); ++k) {
    for (int y = 0; y < h; ++y) {
      std::copy_n(row[k]->row(y), 3 * w, out.row(y) + std::size_t{3} * w * k);
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  double spacing = 0.2;
  int size = 256;
  int centroids = 40;
  std::filesystem::path out_dir = soi::bench::DefaultOutDir();
  CLI::App app{"render quality against the truth"};
  app.add_option("--spacing", spacing, "capture spacing (m)");
  app.add_option("--size", size, "image size (px)");
  app.add_option("--centroids", centroids, "triangle centroids scored");
  app.add_option("--out", out_dir, "output folder");
  CLI11_PARSE(app, argc, argv);
  if (!(spacing > 0.01) || size < 32 || centroids < 1) {
    std::fprintf(stderr, "bad --spacing, --size or --centroids\n");
    return 2;
  }
  std::filesystem::create_directories(out_dir);
  auto scene_or = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  if (!scene_or.ok()) {
    std::fprintf(stderr, "%s\n", scene_or.status().ToString().c_str());
    return 1;
  }
  const scene::Scene& scene = *scene_or;
  auto sim_or = sim::SceneRenderer::Create(scene);
  auto proxy_or = render::ProxyGeometry::Build(*scene.proxy);
  if (!sim_or.ok() || !proxy_or.ok()) {
    std::fprintf(stderr, "scene set-up failed\n");
    return 1;
  }
  const sim::SceneRenderer& sim = **sim_or;
  auto cam = camera::CreateCameraModel(
      {"paraboloid",
       1,
       size,
       size,
       {{"focal_radius", size / 2.0}, {"cx", (size - 1) / 2.0}, {"cy", (size - 1) / 2.0}}});
  if (!cam.ok()) return 1;
  const camera::CameraModel& camera = **cam;
  sim::RenderOptions ro;
  ro.threads = 2;
  const auto shoot = [&](const geom::Vec2d& p) {
    sim::RenderedFrame f;
    if (!sim.Render(camera, geom::SE3d::Translation({p.x(), p.y(), kEyeHeight}), ro, &f).ok()) {
      std::abort();
    }
    return std::move(f.rgb);
  };

  // The zigzag over the hall's walkable cells (room 0: x 0..7, y 0..5).
  scene::FloorPlan plan(scene);
  std::vector<geom::Vec2d> capture;
  int row = 0;
  for (double y = 0.3; y <= 4.7 + 1e-9; y += spacing, ++row) {
    std::vector<geom::Vec2d> line;
    for (double x = 0.3; x <= 6.7 + 1e-9; x += spacing) {
      if (plan.IsWalkable({x, y}) && plan.RoomAt({x, y}) == 0) line.push_back({x, y});
    }
    if (row % 2 == 1) std::reverse(line.begin(), line.end());
    capture.insert(capture.end(), line.begin(), line.end());
  }
  render::MemorySource source(camera.Clone());
  {
    ProgressReporter progress("capture", static_cast<std::int64_t>(capture.size()));
    for (std::size_t k = 0; k < capture.size(); ++k) {
      const geom::Vec2d& p = capture[k];
      auto img = std::make_shared<const image::Image>(shoot(p));
      if (!source.Add(k, geom::SE3d::Translation({p.x(), p.y(), kEyeHeight}), img).ok()) {
        return 1;
      }
      progress.Add();
    }
    progress.Finish();
  }
  auto renderer_or = render::NovelViewRenderer::Create(source, &*proxy_or);
  if (!renderer_or.ok()) return 1;
  render::NovelViewRenderer& renderer = **renderer_or;

  // Triangle centroids (seeded sample of the triangles whose corners see each other: the hall
  // has a column and pedestals in it) and walk-path points every 0.25 m inside the hull.
  std::vector<geom::Vec2d> at_centroids, on_path;
  {
    std::vector<nav::Triangle> tris = renderer.triangulation().triangles();
    std::mt19937 rng(2002);
    std::shuffle(tris.begin(), tris.end(), rng);
    for (const nav::Triangle& t : tris) {
      if (static_cast<int>(at_centroids.size()) >= centroids) break;
      const geom::Vec2d a = capture[t.ids[0]], b = capture[t.ids[1]], c = capture[t.ids[2]];
      if (!plan.Visible(a, b) || !plan.Visible(b, c) || !plan.Visible(a, c)) continue;
      at_centroids.push_back((a + b + c) / 3.0);
    }
    const auto& path = scene.walk_path->points;
    for (std::size_t k = 0; k + 1 < path.size(); ++k) {
      const double len = (path[k + 1] - path[k]).norm();
      for (double s = 0; s < len; s += 0.25) {
        const geom::Vec2d p = path[k] + (path[k + 1] - path[k]) * (s / len);
        if (plan.RoomAt(p) != 0 || !plan.IsWalkable(p)) continue;
        // Points on (or within round-off of) a capture reproduce it exactly (infinite PSNR):
        // they say nothing.
        const nav::Location loc = renderer.Locate(p);
        double w_max = 0;
        for (int i = 0; i < loc.size; ++i) w_max = std::max(w_max, loc.weights[i]);
        if (loc.clamped || w_max > 0.999) continue;
        on_path.push_back(p);
      }
    }
  }

  nlohmann::json report;
  report["scene"] = "gallery";
  report["capture_spacing_m"] = spacing;
  report["captures"] = capture.size();
  report["image_size"] = size;
  report["camera"] = "paraboloid";
  report["grid_step"] = render::WarpOptions{}.grid_step;
  bool goal_met = true;
  for (const auto& [name, points] :
       {std::pair<std::string, const std::vector<geom::Vec2d>*>{"centroids", &at_centroids},
        {"walk_path", &on_path}}) {
    Stats st;
    ProgressReporter progress(name, static_cast<std::int64_t>(points->size()));
    for (std::size_t k = 0; k < points->size(); ++k) {
      const geom::Vec2d p = (*points)[k];
      const image::Image truth = shoot(p);
      const render::View view{&camera, geom::SE3d::Translation({p.x(), p.y(), kEyeHeight})};
      image::Image out[3], cover[3];
      for (int m = 0; m < 3; ++m) {
        if (!renderer.Render(view, kMethods[m], &out[m], nullptr, &cover[m]).ok()) return 1;
      }
      // Every method is scored on the same pixels: those all three cover.
      image::Image mask = cover[0].Clone();
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          mask.row(y)[x] =
              (cover[0].row(y)[x] && cover[1].row(y)[x] && cover[2].row(y)[x]) ? 255 : 0;
        }
      }
      for (int m = 0; m < 3; ++m) {
        auto psnr = image::ComputePsnr(out[m], truth, {.peak = 0, .mask = mask});
        image::SsimOptions so;
        so.mask = mask;
        auto ssim = image::ComputeSsim(out[m], truth, so);
        if (!psnr.ok() || !ssim.ok()) return 1;
        st.psnr[m].push_back(psnr->psnr);
        st.ssim[m].push_back(ssim->ssim);
      }
      if (k < 3) {
        const image::Image strip = SideBySide({&truth, &out[0], &out[1], &out[2]});
        (void)image::WritePng(out_dir / (name + "_" + std::to_string(k) + ".png"), strip);
      }
      progress.Add();
    }
    progress.Finish();
    nlohmann::json j;
    j["viewpoints"] = points->size();
    std::printf("%s (%zu viewpoints, spacing %.2f m, %dx%d omni):\n", name.c_str(), points->size(),
                spacing, size, size);
    for (int m = 0; m < 3; ++m) {
      j[render::MethodName(kMethods[m])] = {{"psnr_db", Mean(st.psnr[m])},
                                            {"ssim", Mean(st.ssim[m])}};
      std::printf("  %-8s PSNR %6.2f dB  SSIM %.4f\n", render::MethodName(kMethods[m]),
                  Mean(st.psnr[m]), Mean(st.ssim[m]));
    }
    const double gain = Mean(st.psnr[2]) - Mean(st.psnr[1]);
    j["proxy_minus_blend_db"] = gain;
    std::printf("  proxy - blend: %+.2f dB (goal >= +2 dB: %s)\n", gain,
                gain >= 2.0 ? "met" : "NOT met");
    goal_met = goal_met && gain >= 2.0;
    report[name] = j;
  }
  report["goal_proxy_2db_over_blend_met"] = goal_met;
  std::ofstream(out_dir / "render_quality.json") << report.dump(2) << "\n";
  std::printf("wrote %s\n", (out_dir / "render_quality.json").string().c_str());
  return 0;
}
