// The feature warp against the proxy warp and blending (cga2003 Figure 7) on the built-in
// gallery: the simulator captures a dense grid over the hall's west half (the pedestal with the
// bronze bust, the column), `Globalize` finds the features (timed: error against run time), and
// novel views at triangle centroids are reconstructed by blend, proxy and feature and scored
// against the simulator's true image (PSNR on the pixels every method covers). Three proxies:
// the scene's own (accurate), one whose boxes are moved 10-30 cm with one missing, and none.
// The capture's poses are the simulator's (an oracle for the poses; the demo measures the
// same methods on bundle poses).
//
//   feature_warp_bench [--spacing M] [--size PX] [--centroids N] [--out DIR]
// Prints the table and writes DIR/feature_warp.json, DIR/figure7.png (blend, proxy, feature,
// truth side by side at one novel view) and DIR/figure7-error.png (their errors, 4x).
#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench_out_dir.hpp"
#include "features_pairs.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/features/globalize.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/report/html.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace {

using namespace soi;
constexpr double kEyeHeight = 1.6;

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

}  // namespace

int main(int argc, char** argv) {
  double spacing = 0.1;
  int size = 384;
  int centroids = 16;
  std::filesystem::path out_dir = soi::bench::DefaultOutDir();
  CLI::App app{"feature warp against proxy warp and blending"};
  app.add_option("--spacing", spacing, "capture spacing (m)");
  app.add_option("--size", size, "image size (px)");
  app.add_option("--centroids", centroids, "triangle centroids scored");
  app.add_option("--out", out_dir, "output folder");
  render::RendererOptions rop;
  app.add_option("--fill-step", rop.feature_warp.fill_step_px,
                 "feature warp: fill-vertex grid (px)");
  app.add_option("--agreement", rop.feature_warp.proxy_agreement_px,
                 "feature warp: a feature agrees with the proxy within this (px)");
  features::GlobalizeOptions gopt;
  app.add_option("--source-spacing", gopt.source_spacing_m, "globalization: source spacing (m)");
  app.add_option("--per-source", gopt.features_per_source, "globalization: corners per source");
  app.add_option("--epsilon", gopt.epsilon_px, "globalization: epsilon (px)");
  app.add_option("--radius", gopt.radius_m, "globalization: propagation radius (m)");
  bool sweep = false, pairs = false;
  app.add_flag("--pairs", pairs,
               "correspondences per image pair by viewpoint distance, globalized against "
               "single-path KLT (DIR/pairs.json)");
  int speed_size = 1024, speed_frames = 10;
  app.add_option("--speed-size", speed_size, "render speed: the view's size (px)");
  app.add_option("--speed-frames", speed_frames, "render speed: frames per method (0: none)");
  app.add_flag("--sweep", sweep,
               "error against run time: the globalization's epsilon, corners per source and "
               "propagation radius varied one at a time (no proxy), DIR/sweep.json and sweep.svg");
  CLI11_PARSE(app, argc, argv);
  std::filesystem::create_directories(out_dir);
  auto scene_or = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  if (!scene_or.ok()) return 1;
  const scene::Scene& scene = *scene_or;
  auto sim_or = sim::SceneRenderer::Create(scene);
  if (!sim_or.ok()) return 1;
  const sim::SceneRenderer& sim = **sim_or;
  auto cam = camera::CreateCameraModel(camera::NominalParaboloidSpec(size, size));
  if (!cam.ok()) return 1;
  const camera::CameraModel& camera = **cam;
  sim::RenderOptions ro;
  ro.threads = 2;
  const auto pose_at = [](const geom::Vec2d& p) {
    return geom::SE3d::Translation({p.x(), p.y(), kEyeHeight});
  };
  const auto shoot = [&](const geom::Vec2d& p) {
    sim::RenderedFrame f;
    if (!sim.Render(camera, pose_at(p), ro, &f).ok()) std::abort();
    return std::move(f.rgb);
  };

  // The proxies: the scene's, its boxes moved 10-30 cm (the last one left out), none. The moved
  // one is the scene file's proxy section edited and loaded back.
  YAML::Node doc = YAML::LoadFile(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> mag(0.10, 0.30), ang(0, 2 * M_PI);
    YAML::Node boxes = doc["proxy"]["boxes"];
    YAML::Node kept(YAML::NodeType::Sequence);
    for (std::size_t i = 0; i + 1 < boxes.size(); ++i) {
      const double m = mag(rng), a = ang(rng);
      YAML::Node b = YAML::Clone(boxes[i]);
      for (const char* k : {"min", "max"}) {
        b[k][0] = b[k][0].as<double>() + m * std::cos(a);
        b[k][1] = b[k][1].as<double>() + m * std::sin(a);
      }
      kept.push_back(b);
    }
    doc["proxy"]["boxes"] = kept;
  }
  const std::filesystem::path moved_file = out_dir / "gallery-proxy-moved.yaml";
  std::ofstream(moved_file) << YAML::Dump(doc) << "\n";
  auto moved_scene = scene::LoadScene(moved_file);
  if (!moved_scene.ok()) {
    std::fprintf(stderr, "%s\n", moved_scene.status().ToString().c_str());
    return 1;
  }
  const scene::Proxy moved = *moved_scene->proxy;
  auto proxy_exact = render::ProxyGeometry::Build(*scene.proxy);
  auto proxy_moved = render::ProxyGeometry::Build(moved);
  if (!proxy_exact.ok() || !proxy_moved.ok()) {
    std::fprintf(stderr, "proxy: %s\n", proxy_moved.status().ToString().c_str());
    return 1;
  }

  // The capture: a grid over x 1.0-3.2, y 1.8-3.8 (around the west pedestal), walkable cells.
  scene::FloorPlan plan(scene);
  std::vector<geom::Vec2d> capture;
  for (double y = 1.8; y <= 3.8 + 1e-9; y += spacing) {
    for (double x = 1.0; x <= 3.2 + 1e-9; x += spacing) {
      if (plan.IsWalkable({x, y})) capture.push_back({x, y});
    }
  }
  render::MemorySource source(camera.Clone());
  std::vector<features::FeatureImage> images;
  std::vector<std::shared_ptr<const image::Image>> frames;
  {
    ProgressReporter progress("capture", static_cast<std::int64_t>(capture.size()));
    for (std::size_t k = 0; k < capture.size(); ++k) {
      auto img = std::make_shared<const image::Image>(shoot(capture[k]));
      if (!source.Add(static_cast<nav::SampleId>(k), pose_at(capture[k]), img).ok()) return 1;
      images.push_back({static_cast<nav::SampleId>(k), pose_at(capture[k]), capture[k]});
      frames.push_back(img);
      progress.Add();
    }
    progress.Finish();
  }
  const features::ImageLoader load = [&](std::size_t i) -> Result<image::Image> {
    return frames.at(i)->Clone();
  };
  features::GlobalizeStats gs;
  const auto t0 = std::chrono::steady_clock::now();
  auto set = features::Globalize(camera, images, load, gopt, &gs);
  const double globalize_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!set.ok()) {
    std::fprintf(stderr, "%s\n", set.status().ToString().c_str());
    return 1;
  }
  const render::FeatureMesh mesh = render::FeatureMesh::From(*set);
  std::printf(
      "globalization: %zu images, %zu labels, %zu triangulated in %.1f s (%.1f min per "
      "1000 images)\n",
      gs.images, gs.labels, gs.triangulated, globalize_s,
      globalize_s / 60 * 1000 / static_cast<double>(gs.images));

  struct Variant {
    const char* name;
    const render::ProxyGeometry* proxy;
  };
  const Variant variants[3] = {{"accurate proxy", &*proxy_exact},
                               {"proxy off by 10-30 cm", &*proxy_moved},
                               {"no proxy", nullptr}};
  std::vector<geom::Vec2d> at;
  {
    auto probe = render::NovelViewRenderer::Create(source, nullptr, {}, &mesh);
    if (!probe.ok()) return 1;
    std::vector<nav::Triangle> tris = (*probe)->triangulation().triangles();
    std::mt19937 rng(2003);
    std::shuffle(tris.begin(), tris.end(), rng);
    for (const nav::Triangle& t : tris) {
      if (static_cast<int>(at.size()) >= centroids) break;
      const geom::Vec2d a = capture[static_cast<std::size_t>(t.ids[0])],
                        b = capture[static_cast<std::size_t>(t.ids[1])],
                        c = capture[static_cast<std::size_t>(t.ids[2])];
      if (!plan.Visible(a, b) || !plan.Visible(b, c) || !plan.Visible(a, c)) continue;
      at.push_back((a + b + c) / 3.0);
    }
  }
  std::vector<image::Image> truths;
  for (const geom::Vec2d& p : at) truths.push_back(shoot(p));

  if (pairs) {
    features::GlobalizeOptions single = gopt;
    single.merge = false;
    auto alone = features::Globalize(camera, images, load, single);
    if (!alone.ok()) return 1;
    std::vector<geom::Vec2d> plane;
    for (const features::FeatureImage& im : images) plane.push_back(im.plane_position);
    const double band = 0.25;
    const int bands = 8;
    const auto g = features::testing::PairsByDistance(plane, *set, band, bands);
    const auto one = features::testing::PairsByDistance(plane, *alone, band, bands, true);
    nlohmann::json rows = nlohmann::json::array();
    std::printf("%-12s %14s %14s %8s\n", "distance", "globalized", "single path", "ratio");
    for (int k = 0; k < bands; ++k) {
      const auto i = static_cast<std::size_t>(k);
      std::printf("%4.2f-%4.2f m %14.1f %14.1f %7.2fx\n", band * k, band * (k + 1), g[i], one[i],
                  one[i] > 0 ? g[i] / one[i] : 0.0);
      rows.push_back({{"from_m", band * k},
                      {"to_m", band * (k + 1)},
                      {"globalized", g[i]},
                      {"single_path", one[i]}});
    }
    std::ofstream(out_dir / "pairs.json") << rows.dump(2) << "\n";
    return 0;
  }
  if (sweep) {
    // One parameter at a time around the defaults; the feature warp without a proxy (where
    // the features alone make the view) against blending, and the globalization's time.
    struct Config {
      std::string series;
      double value;
      features::GlobalizeOptions o;
    };
    std::vector<Config> configs;
    for (double e : {0.5, 1.0, 2.0, 3.0}) {
      Config c{"epsilon (px)", e, gopt};
      c.o.epsilon_px = e;
      configs.push_back(c);
    }
    for (int n : {100, 200, 400, 800}) {
      Config c{"corners per source", static_cast<double>(n), gopt};
      c.o.features_per_source = n;
      configs.push_back(c);
    }
    for (double r : {0.3, 0.6, 1.2, 2.4}) {
      Config c{"propagation radius (m)", r, gopt};
      c.o.radius_m = r;
      configs.push_back(c);
    }
    auto plain = render::NovelViewRenderer::Create(source, nullptr, rop, &mesh);
    if (!plain.ok()) return 1;
    // Scored on the pixels both blending and the feature warp cover.
    std::vector<image::Image> blend_out(at.size()), blend_cover(at.size());
    for (std::size_t k = 0; k < at.size(); ++k) {
      if (!(*plain)
               ->Render({&camera, pose_at(at[k])}, render::Method::kBlend, &blend_out[k], nullptr,
                        &blend_cover[k])
               .ok()) {
        return 1;
      }
    }
    nlohmann::json rows = nlohmann::json::array();
    std::map<std::string, report::PlotSeries> series;
    const char* colours[3] = {"#4a7bd0", "#d0674a", "#3a9d5d"};
    std::printf("%-24s %8s %10s %8s %8s %12s\n", "parameter", "value", "globalize", "labels",
                "points", "feature-blend");
    for (const Config& c : configs) {
      features::GlobalizeStats cs;
      const auto c0 = std::chrono::steady_clock::now();
      auto cset = features::Globalize(camera, images, load, c.o, &cs);
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
      if (!cset.ok()) return 1;
      const render::FeatureMesh cmesh = render::FeatureMesh::From(*cset);
      auto r = render::NovelViewRenderer::Create(source, nullptr, rop, &cmesh);
      if (!r.ok()) return 1;
      std::vector<double> db, blend_db;
      for (std::size_t k = 0; k < at.size(); ++k) {
        image::Image out, cover;
        if (!(*r)->Render({&camera, pose_at(at[k])}, render::Method::kFeature, &out, nullptr,
                          &cover)
                 .ok()) {
          return 1;
        }
        for (int y = 0; y < size; ++y) {
          for (int x = 0; x < size; ++x) {
            if (blend_cover[k].row(y)[x] == 0) cover.row(y)[x] = 0;
          }
        }
        db.push_back(image::ComputePsnr(out, truths[k], {.peak = 0, .mask = cover})->psnr);
        blend_db.push_back(
            image::ComputePsnr(blend_out[k], truths[k], {.peak = 0, .mask = cover})->psnr);
      }
      const double gain = Mean(db) - Mean(blend_db);
      std::printf("%-24s %8g %9.1fs %8zu %8zu %+11.2f dB\n", c.series.c_str(), c.value, secs,
                  cs.labels, cs.triangulated, gain);
      rows.push_back({{"parameter", c.series},
                      {"value", c.value},
                      {"globalize_s", secs},
                      {"labels", cs.labels},
                      {"triangulated", cs.triangulated},
                      {"feature_over_blend_db", gain}});
      report::PlotSeries& ps = series[c.series];
      ps.name = c.series;
      ps.colour = colours[series.size() % 3];
      ps.x.push_back(secs);
      ps.y.push_back(std::max(0.0, gain));
    }
    std::vector<report::PlotSeries> all;
    for (auto& [name, ps] : series) all.push_back(ps);
    std::ofstream(out_dir / "sweep.json") << rows.dump(2) << "\n";
    if (!report::WriteTextFile(
             out_dir / "sweep.svg",
             report::LinePlotSvg(all,
                                 "feature warp without a proxy: gain over "
                                 "blending against globalization time",
                                 "globalization time (s, 2 cores)", "PSNR over blend (dB)"))
             .ok()) {
      return 1;
    }
    std::printf("wrote %s and sweep.svg\n", (out_dir / "sweep.json").string().c_str());
    return 0;
  }

  nlohmann::json report;
  report["captures"] = capture.size();
  report["spacing_m"] = spacing;
  report["image_size"] = size;
  report["poses"] = "simulator (oracle)";
  report["globalize_s"] = globalize_s;
  report["labels"] = gs.labels;
  report["triangulated"] = gs.triangulated;
  std::printf("%-24s %10s %10s %10s %12s\n", "PSNR at centroids (dB)", "blend", "proxy", "feature",
              "feature-best");
  for (const Variant& v : variants) {
    auto r = render::NovelViewRenderer::Create(source, v.proxy, rop, &mesh);
    if (!r.ok()) return 1;
    const render::Method methods[3] = {render::Method::kBlend, render::Method::kProxy,
                                       render::Method::kFeature};
    std::vector<double> psnr[3];
    double feature_ms = 0, contradicted = 0, feature_vertices = 0;
    for (std::size_t k = 0; k < at.size(); ++k) {
      const render::View view{&camera, pose_at(at[k])};
      image::Image out[3], cover[3];
      bool have[3] = {false, false, false};
      for (int m = 0; m < 3; ++m) {
        if (methods[m] == render::Method::kProxy && v.proxy == nullptr) continue;
        const auto t1 = std::chrono::steady_clock::now();
        render::RenderInfo info;
        if (!(*r)->Render(view, methods[m], &out[m], &info, &cover[m]).ok()) return 1;
        if (m == 2) {
          for (int i = 0; i < info.images_used; ++i) {
            contradicted += info.feature[static_cast<std::size_t>(i)].contradicted;
            feature_vertices += info.feature[static_cast<std::size_t>(i)].feature_vertices;
          }
          feature_ms +=
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1)
                  .count();
        }
        have[m] = true;
      }
      image::Image mask = cover[0].Clone();
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          bool all = true;
          for (int m = 0; m < 3; ++m) all = all && (!have[m] || cover[m].row(y)[x] != 0);
          mask.row(y)[x] = all ? 255 : 0;
        }
      }
      for (int m = 0; m < 3; ++m) {
        if (!have[m]) continue;
        auto p = image::ComputePsnr(out[m], truths[k], {.peak = 0, .mask = mask});
        if (!p.ok()) return 1;
        psnr[m].push_back(p->psnr);
      }
      if (k == 0 && v.proxy == &*proxy_exact) {
        // Figure 7: blend, proxy, feature, truth.
        const image::Image* row[4] = {&out[0], &out[1], &out[2], &truths[k]};
        image::Image fig(4 * size, size, image::PixelFormat::kRgb8);
        for (int i = 0; i < 4; ++i) {
          for (int y = 0; y < size; ++y) {
            std::copy_n(row[i]->row(y), 3 * size, fig.row(y) + std::size_t{3} * size * i);
          }
        }
        if (!image::WritePng((out_dir / "figure7.png").string(), fig).ok()) return 1;
        // Their errors against the truth, 4x amplified (grey; black: no error or not covered).
        image::Image err(3 * size, size, image::PixelFormat::kGray8);
        for (int i = 0; i < 3; ++i) {
          for (int y = 0; y < size; ++y) {
            for (int x = 0; x < size; ++x) {
              int e = 0;
              for (int ch = 0; ch < 3; ++ch) {
                e += std::abs(static_cast<int>(row[i]->row(y)[3 * x + ch]) -
                              static_cast<int>(truths[k].row(y)[3 * x + ch]));
              }
              err.row(y)[size * i + x] =
                  mask.row(y)[x] != 0 ? static_cast<std::uint8_t>(std::min(255, 4 * e / 3)) : 0;
            }
          }
        }
        if (!image::WritePng((out_dir / "figure7-error.png").string(), err).ok()) return 1;
      }
    }
    const double b = Mean(psnr[0]), p = psnr[1].empty() ? NAN : Mean(psnr[1]), f = Mean(psnr[2]);
    std::printf(
        "%-24s %10.2f %10.2f %10.2f %+12.2f   (%.0f ms a frame, %.0f%% of features contradict the "
        "proxy)\n",
        v.name, b, p, f, f - (std::isnan(p) ? b : std::max(p, b)),
        feature_ms / static_cast<double>(std::max<std::size_t>(1, at.size())),
        100.0 * contradicted / std::max(1.0, feature_vertices));
    nlohmann::json j;
    j["blend_db"] = b;
    if (!std::isnan(p)) j["proxy_db"] = p;
    j["feature_db"] = f;
    j["feature_ms_per_frame"] =
        feature_ms / static_cast<double>(std::max<std::size_t>(1, at.size()));
    report["variants"][v.name] = j;
  }
  // Render speed at a larger view (the captures stay at their size): proxy against feature,
  // with and without the proxy, frames along a line through the capture, alternating methods.
  if (speed_frames > 0) {
    auto view_cam =
        camera::CreateCameraModel(camera::NominalParaboloidSpec(speed_size, speed_size));
    if (!view_cam.ok()) return 1;
    auto with_proxy = render::NovelViewRenderer::Create(source, &*proxy_exact, rop, &mesh);
    auto no_proxy = render::NovelViewRenderer::Create(source, nullptr, rop, &mesh);
    if (!with_proxy.ok() || !no_proxy.ok()) return 1;
    struct Timed {
      const char* name;
      render::NovelViewRenderer* r;
      render::Method m;
      double ms = 0;
    };
    Timed timed[3] = {{"proxy warp", with_proxy->get(), render::Method::kProxy},
                      {"feature warp with the proxy", with_proxy->get(), render::Method::kFeature},
                      {"feature warp, no proxy", no_proxy->get(), render::Method::kFeature}};
    image::Image out;
    for (int f = 0; f < speed_frames; ++f) {
      const geom::Vec2d p(1.3 + 1.4 * f / std::max(1, speed_frames - 1), 2.75);
      for (Timed& t : timed) {
        const auto t1 = std::chrono::steady_clock::now();
        if (!t.r->Render({view_cam->get(), pose_at(p)}, t.m, &out).ok()) return 1;
        t.ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1)
                    .count();
      }
    }
    std::printf("render speed at %d x %d (2 threads, %d frames each):\n", speed_size, speed_size,
                speed_frames);
    for (const Timed& t : timed) {
      const double ms = t.ms / speed_frames;
      std::printf("  %-28s %7.1f ms a frame (%5.1f fps), %.2fx the proxy warp's time\n", t.name, ms,
                  1e3 / ms, t.ms / timed[0].ms);
      report["speed"][t.name] = {{"ms_per_frame", ms}, {"size", speed_size}};
    }
  }
  std::ofstream(out_dir / "feature_warp.json") << report.dump(2) << "\n";
  std::printf("wrote %s\n", (out_dir / "feature_warp.json").string().c_str());
  return 0;
}
