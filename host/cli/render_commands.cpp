// `soi render SEA.soi|RUN --path PATH --out DIR [--method nearest|blend|proxy] [--view
// omni|cylindrical|planar] [--size WxH] [--fov DEG] [--poses bundle.json | --truth-log
// truth.csv] [--scene SCENE] [--step M] [--truth]`: novel views along a path
// (docs/reconstruction.md), as numbered PNGs, frames.json and an HTML page showing them.
// SEA.soi (from `soi compress`) is read through the prefetcher's cut over a bandwidth-limited
// reader, each frame waiting for the cut to catch up (docs/prefetching.md); RUN is a capture
// dataset read directly. --truth also renders the simulator's true image of every frame and
// scores the reconstruction against it.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>

#include "commands.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/scene/find.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/prefetch/prefetch_source.hpp"
#include "soi/host/render/path_file.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/render/views.hpp"
#include "soi/host/report/html.hpp"
#include "soi/hw_sim/truth/truth_renderer.hpp"
#include "truth_log.hpp"

namespace soi::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kCommand = "render";  // Fail's prefix: "soi render: ..."

struct RenderArgs {
  std::string run, path, out, method = "proxy", view = "omni", size = "512x512", poses, truth,
                              scene;
  double fov = 60, step = 0.05, pitch = 0;
  int threads = 2;
  bool truth_images = false;
  bool real_time = false;
  double budget_mb = 256, reader_mb_s = 40, speed = 0.5;
};

// The mean distance from p to the images of a simplex: the paper's measure of how far the images
// a frame is made from are (Table 3 compares it for the cut and for every captured image).
double TrioDistance(const geom::Vec2d& p, const std::unordered_map<std::uint64_t, geom::Vec2d>& at,
                    const nav::SampleId* ids, int n) {
  double sum = 0;
  int used = 0;
  for (int k = 0; k < n; ++k) {
    auto it = at.find(static_cast<std::uint64_t>(ids[k]));
    if (it == at.end()) continue;
    sum += (it->second - p).norm();
    ++used;
  }
  return used > 0 ? sum / used : 0.0;
}

// PSNR over the pixels the true image sees (the simulator's surface ids; the black outside the
// mirror's circle would otherwise count as perfect agreement). +inf for identical pixels.
double MaskedPsnr(const image::Image& a, const sim::TruthImage& truth) {
  double se = 0;
  std::size_t n = 0;
  for (int y = 0; y < a.height(); ++y) {
    const std::uint8_t* pa = a.row(y);
    const std::uint8_t* pb = truth.rgb.row(y);
    for (int x = 0; x < a.width(); ++x) {
      if (!truth.Seen(x, y)) continue;
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(pa[3 * x + c]) - pb[3 * x + c];
        se += d * d;
      }
      n += 3;
    }
  }
  if (n == 0) return 0;
  return se == 0 ? std::numeric_limits<double>::infinity()
                 : 10 * std::log10(255.0 * 255.0 / (se / static_cast<double>(n)));
}

// The viewer's path: points on the capture plane (with a view each when the file gives one) and
// the scene it came from, if any.
struct PathInput {
  std::vector<render::PathPoint> points;
  std::optional<scene::Scene> scene;
};

// A scene name that is found nowhere fails here, naming where it was looked for; a file that does
// not exist is nullopt (the caller says what it expected).
std::optional<scene::Scene> LoadSceneArg(const std::string& name_or_file) {
  auto p = scene::FindScene(name_or_file);
  if (!p.ok()) Fail(kCommand, kExitCannotOpen, p.status().message());
  if (!fs::exists(*p)) return std::nullopt;
  auto s = scene::LoadScene(*p);
  if (!s.ok()) Fail(kCommand, kExitCannotOpen, s.status().ToString());
  return std::move(*s);
}

// A path file (render/path_file.hpp: CSV x,y or a recorded walk, YAML points or walk_path), or a
// scene (name or file) with a walk_path.
PathInput LoadPath(const std::string& arg) {
  PathInput in;
  const fs::path p = arg;
  const std::string ext = p.extension().string();
  bool scene_file = false;
  if (fs::exists(p) && (ext == ".yaml" || ext == ".yml")) {
    try {
      scene_file = static_cast<bool>(YAML::LoadFile(arg)["rooms"]);
    } catch (const YAML::Exception& e) {
      Fail(kCommand, kExitCannotOpen, arg + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
    }
  }
  if (ext == ".csv" || ((ext == ".yaml" || ext == ".yml") && fs::exists(p) && !scene_file)) {
    auto file = render::ReadPathFile(p);
    if (!file.ok()) Fail(kCommand, kExitCannotOpen, file.status().ToString());
    in.points = std::move(file->points);
  } else {
    in.scene = LoadSceneArg(arg);
    if (!in.scene) Fail(kCommand, kExitCannotOpen, arg + ": no such scene or path file");
    if (!in.scene->walk_path) Fail(kCommand, kExitCannotOpen, arg + ": the scene has no walk_path");
    for (const geom::Vec2d& q : in.scene->walk_path->points) {
      if (!q.allFinite())
        Fail(kCommand, kExitCannotOpen, arg + ": walk_path: a point is not finite");
      render::PathPoint pp;
      pp.x = q.x();
      pp.y = q.y();
      in.points.push_back(pp);
    }
  }
  if (in.points.empty()) Fail(kCommand, kExitCannotOpen, arg + ": the path has no points");
  return in;
}

// The image source of RUN. A capture dataset for now; the compressed sea's reader is the other
// kind this will open.
std::unique_ptr<render::ImageSource> OpenSource(const RenderArgs& a) {
  render::DatasetPoses poses;
  if (!a.poses.empty()) {
    poses.kind = render::DatasetPoses::Kind::kBundle;
    poses.bundle_json = a.poses;
  }
  auto src = render::DatasetSource::Open(a.run, poses);
  if (!src.ok()) Fail(kCommand, kExitCannotOpen, src.status().ToString());
  if (a.truth.empty()) return std::move(*src);
  // The truth log's planar pose at each frame's capture time (height as recorded).
  auto truth = ReadTruthLog(a.truth);
  if (!truth.ok()) Fail(kCommand, kExitCannotOpen, truth.status().ToString());
  render::DatasetPoses given;
  given.kind = render::DatasetPoses::Kind::kGiven;
  for (const render::SourceNode& n : (*src)->nodes()) {
    const auto& rec = (*src)->reader().record(static_cast<std::size_t>(n.id));
    const TruthSample s = TruthAt(*truth, static_cast<double>(rec.capture_time_ns) * 1e-9);
    given.given[static_cast<std::size_t>(n.id)] =
        geom::SE3d(geom::SE3d::Quat(Eigen::AngleAxisd(s.yaw, Eigen::Vector3d::UnitZ())),
                   {s.x, s.y, n.T_world_camera.translation().z()});
  }
  auto with_truth = render::DatasetSource::Open(a.run, given);
  if (!with_truth.ok()) Fail(kCommand, kExitCannotOpen, with_truth.status().ToString());
  return std::move(*with_truth);
}

void Run(const RenderArgs& a) {
  auto method = render::ParseMethod(a.method);
  if (!method.ok()) Fail(kCommand, kExitUsage, method.status().message());
  render::ViewSpec spec;
  if (a.view == "omni") {
    spec.kind = render::ViewKind::kOmni;
  } else if (a.view == "cylindrical") {
    spec.kind = render::ViewKind::kCylindrical;
  } else if (a.view == "planar") {
    spec.kind = render::ViewKind::kPlanar;
  } else {
    Fail(kCommand, kExitUsage, "--view " + a.view + ": expected omni, cylindrical or planar");
  }
  if (std::sscanf(a.size.c_str(), "%dx%d", &spec.width, &spec.height) != 2) {
    Fail(kCommand, kExitUsage, "--size " + a.size + ": expected WxH, e.g. 512x512");
  }
  spec.fov_deg = a.fov;
  spec.pitch_deg = a.pitch;
  if (!(a.step > 0)) Fail(kCommand, kExitUsage, "--step: expected a positive distance in metres");
  if (!a.poses.empty() && !a.truth.empty())
    Fail(kCommand, kExitUsage, "give --poses or --truth-log, not both");

  PathInput path = LoadPath(a.path);
  if (!a.scene.empty()) {
    path.scene = LoadSceneArg(a.scene);
    if (!path.scene) Fail(kCommand, kExitCannotOpen, a.scene + ": no such scene");
  }
  // The images: a container through the prefetcher's cut, or a capture dataset directly.
  const bool sea_input = fs::is_regular_file(a.run);
  std::unique_ptr<prefetch::PrefetchedSea> sea;
  std::unique_ptr<render::ImageSource> source;
  if (sea_input) {
    if (!a.poses.empty() || !a.truth.empty())
      Fail(kCommand, kExitUsage,
           "--poses and --truth-log apply to a capture dataset; " + a.run +
               " carries its own poses");
    prefetch::PrefetchedSeaOptions po;
    po.prefetcher.cut.budget_mb = a.budget_mb;
    po.bytes_per_second = a.reader_mb_s * 1e6;
    auto opened = prefetch::PrefetchedSea::Open(a.run, po);
    if (!opened.ok()) Fail(kCommand, kExitCannotOpen, opened.status().ToString());
    sea = std::move(*opened);
  } else {
    source = OpenSource(a);
  }
  const camera::CameraModel& capture_camera = sea ? sea->camera() : source->camera();
  const std::vector<render::SourceNode>& capture_nodes = sea ? sea->all_nodes() : source->nodes();
  auto view_cam = render::MakeViewCamera(spec, capture_camera);
  if (!view_cam.ok()) Fail(kCommand, kExitUsage, view_cam.status().ToString());

  std::optional<render::ProxyGeometry> proxy;
  if (path.scene && path.scene->proxy) {
    auto p = render::ProxyGeometry::Build(*path.scene->proxy);
    if (!p.ok()) Fail(kCommand, kExitCannotOpen, path.scene->name + ": " + p.status().ToString());
    proxy = std::move(*p);
  }
  if (*method == render::Method::kProxy && !proxy) {
    Fail(kCommand, kExitUsage,
         "--method proxy needs a scene with a proxy (a scene as PATH, or --scene)");
  }
  render::RendererOptions ro;
  ro.threads = a.threads;
  std::unique_ptr<render::NovelViewRenderer> direct;
  std::unique_ptr<prefetch::CutRenderer> through_cut;
  if (sea) {
    prefetch::CutRendererOptions co;
    co.renderer = ro;
    // Offline: every frame from the cut that has caught up with it; in real time the frame uses
    // whatever the cut holds when its time comes.
    co.wait_idle_s = a.real_time ? 0 : 10;
    auto r = prefetch::CutRenderer::Create(*sea, proxy ? &*proxy : nullptr, co);
    if (!r.ok()) Fail(kCommand, kExitUsage, r.status().ToString());
    through_cut = std::move(*r);
  } else {
    auto r = render::NovelViewRenderer::Create(*source, proxy ? &*proxy : nullptr, ro);
    if (!r.ok()) Fail(kCommand, kExitUsage, r.status().ToString());
    direct = std::move(*r);
  }
  std::unique_ptr<sim::TruthRenderer> truth_renderer;
  if (a.truth_images) {
    if (!path.scene)
      Fail(kCommand, kExitUsage, "--truth needs the scene (a scene as PATH, or --scene)");
    auto t = sim::TruthRenderer::Create(*path.scene);
    if (!t.ok()) Fail(kCommand, kExitCannotOpen, t.status().ToString());
    truth_renderer = std::move(*t);
  }

  // Eye height: the captures' mean; viewpoints every --step metres, facing along the path.
  double height = 0;
  for (const render::SourceNode& n : capture_nodes) height += n.T_world_camera.translation().z();
  height /= static_cast<double>(capture_nodes.size());
  struct Viewpoint {
    geom::Vec2d p;
    double yaw;                       // radians
    std::optional<double> pitch_deg;  // the file's, else --pitch
    std::optional<double> fov_deg;    // the file's, else --fov
  };
  std::vector<Viewpoint> views;
  bool has_views = !path.points.empty();
  for (const render::PathPoint& q : path.points) has_views = has_views && q.yaw_deg.has_value();
  if (has_views) {
    // A recorded walk: one frame per sample, looking where it looked.
    for (const render::PathPoint& q : path.points) {
      views.push_back({{q.x, q.y}, *q.yaw_deg * M_PI / 180.0, q.pitch_deg, q.fov_deg});
    }
  } else {
    for (std::size_t k = 0; k + 1 < path.points.size(); ++k) {
      const geom::Vec2d p0(path.points[k].x, path.points[k].y);
      const geom::Vec2d d = geom::Vec2d(path.points[k + 1].x, path.points[k + 1].y) - p0;
      const double len = d.norm();
      if (len <= 0) continue;
      const double yaw = std::atan2(d.y(), d.x());
      for (double s = 0; s < len; s += a.step) views.push_back({p0 + d * (s / len), yaw, {}, {}});
    }
    if (path.points.size() == 1 || views.empty())
      views.push_back({{path.points.back().x, path.points.back().y}, 0, {}, {}});
  }

  fs::create_directories(a.out);
  ProgressReporter progress("render", static_cast<std::int64_t>(views.size()),
                            ProgressOutput::Stderr(), SteadyClock::Instance(), {.unit = "frames"});
  std::size_t clamped = 0, failed = 0;
  // The page of every frame (and its true image), written when the last frame is.
  std::ostringstream along;
  along << views.size() << " frames every " << a.step << " m along " << a.path;
  std::string html = "<p>" + report::HtmlEscape(along.str()) + "</p>\n";
  image::Image frame;
  double current_fov = spec.fov_deg;
  nlohmann::json frames_json = nlohmann::json::array();
  std::vector<double> psnrs, ssims;
  // Every captured image, for the distance to the images a frame could have used at best.
  nav::Delaunay2 all_captures;
  std::unordered_map<std::uint64_t, geom::Vec2d> capture_at;
  {
    std::vector<nav::Sample2> samples;
    for (const render::SourceNode& n : capture_nodes) {
      samples.push_back({n.id, n.plane_position});
      capture_at[static_cast<std::uint64_t>(n.id)] = n.plane_position;
    }
    all_captures.insert(samples);
  }
  nav::Locator2 all_locator(all_captures);
  double sum_used = 0, sum_best = 0, render_s = 0, walked_m = 0;
  // --real-time: frame k is due step/speed seconds after frame k - 1, as for a viewer walking.
  const auto walk_start = std::chrono::steady_clock::now();
  const double frame_s = a.step / a.speed;
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (a.real_time) {
      std::this_thread::sleep_until(
          walk_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double>(frame_s * static_cast<double>(k))));
    }
    render::ViewSpec vs = spec;
    vs.pitch_deg = views[k].pitch_deg.value_or(spec.pitch_deg);
    vs.fov_deg = views[k].fov_deg.value_or(spec.fov_deg);
    if (vs.kind == render::ViewKind::kPlanar && vs.fov_deg != current_fov) {
      // A recorded walk's zoom: the planar camera of that field of view.
      view_cam = render::MakeViewCamera(vs, capture_camera);
      if (!view_cam.ok()) Fail(kCommand, kExitUsage, view_cam.status().ToString());
      current_fov = vs.fov_deg;
    }
    const geom::SE3d T =
        render::ViewPose(vs, {views[k].p.x(), views[k].p.y(), height}, views[k].yaw);
    render::RenderInfo info;
    // The walking velocity along the path, for the prefetcher's prediction.
    const geom::Vec2d velocity =
        k + 1 < views.size() && (views[k + 1].p - views[k].p).norm() > 0
            ? geom::Vec2d((views[k + 1].p - views[k].p).normalized() * a.speed)
            : geom::Vec2d::Zero();
    const auto render_start = std::chrono::steady_clock::now();
    const Status s =
        through_cut ? through_cut->Render({view_cam->get(), T}, *method, &frame, &info, velocity)
                    : direct->Render({view_cam->get(), T}, *method, &frame, &info);
    render_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
    if (k > 0) walked_m += (views[k].p - views[k - 1].p).norm();
    if (!s.ok()) ++failed;
    if (info.outside_hull) ++clamped;
    const nav::Location best = all_locator.locate(views[k].p);
    const double d_used = TrioDistance(views[k].p, capture_at, info.ids.data(), info.images_used);
    const double d_best =
        TrioDistance(views[k].p, capture_at, best.ids.data(), std::min(best.size, 3));
    sum_used += d_used;
    sum_best += d_best;
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05zu.png", k);
    if (Status w = image::WritePng(fs::path(a.out) / name, frame); !w.ok()) {
      Fail(kCommand, kExitOutputError, w.ToString());
    }
    nlohmann::json fj = {{"file", name},
                         {"x", views[k].p.x()},
                         {"y", views[k].p.y()},
                         {"yaw_deg", views[k].yaw * 180 / M_PI},
                         {"outside_hull", info.outside_hull},
                         {"rendered", s.ok()},
                         {"trio_distance_m", d_used},
                         {"trio_distance_all_m", d_best}};
    std::ostringstream title;
    title << name << " (" << views[k].p.x() << ", " << views[k].p.y() << ")"
          << (info.outside_hull ? " outside the capture hull" : "");
    std::string truth_img, caption;
    if (truth_renderer && s.ok()) {
      sim::TruthSettings tro;
      tro.threads = a.threads;
      sim::TruthImage truth;
      if (Status t = truth_renderer->Render(*view_cam->get(), T, tro, &truth); !t.ok())
        Fail(kCommand, kExitOutputError,
             "true image of " + std::string(name) + ": " + t.ToString());
      char tname[32];
      std::snprintf(tname, sizeof(tname), "truth_%05zu.png", k);
      if (Status w = image::WritePng(fs::path(a.out) / tname, truth.rgb); !w.ok())
        Fail(kCommand, kExitOutputError, w.ToString());
      const double psnr = MaskedPsnr(frame, truth);
      auto ssim = image::ComputeSsim(frame, truth.rgb);
      fj["truth"] = tname;
      fj["psnr_db"] = std::isfinite(psnr) ? nlohmann::json(psnr) : nlohmann::json("inf");
      if (ssim.ok()) fj["ssim"] = ssim->ssim;
      if (std::isfinite(psnr) && !info.outside_hull) psnrs.push_back(psnr);
      if (ssim.ok() && !info.outside_hull) ssims.push_back(ssim->ssim);
      truth_img = report::ImageTag(tname, "the simulator's true image");
      std::ostringstream c;
      c << name << ": PSNR " << psnr << " dB against the true image";
      caption = c.str();
    }
    html += report::ImageFigure(name, title.str(), caption, truth_img);
    frames_json.push_back(fj);
    progress.Add();
  }
  progress.Finish();
  if (Status w = report::WriteTextFile(
          fs::path(a.out) / "index.html",
          report::HtmlPage(std::string("soi render: ") + render::MethodName(*method) + ", " +
                               a.view + " " + a.size,
                           html, "img{max-width:32%;margin:2px}"));
      !w.ok())
    Fail(kCommand, kExitOutputError, w.ToString());
  nlohmann::json summary = {{"frames", views.size()},
                            {"mean_render_ms", 1e3 * render_s / std::max<double>(views.size(), 1)},
                            {"outside_hull", clamped},
                            {"without_images", failed},
                            {"method", render::MethodName(*method)},
                            {"view", a.view},
                            {"size", a.size},
                            {"source", sea ? "container through the prefetcher's cut" : "dataset"}};
  auto mean = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x;
    return v.empty() ? 0.0 : m / static_cast<double>(v.size());
  };
  if (truth_renderer) {
    summary["truth_frames_scored"] = psnrs.size();
    summary["mean_psnr_db"] = mean(psnrs);
    summary["mean_ssim"] = mean(ssims);
  }
  if (through_cut) {
    const prefetch::CutStats st = sea->prefetcher().stats();
    summary["prefetch"] = {
        {"pace", a.real_time ? "real time" : "offline (waits for the cut)"},
        {"speed_m_s", a.speed},
        // Frames slower than step/speed walk slower than asked: said here.
        {"walked_speed_m_s", walked_m / std::max(std::chrono::duration<double>(
                                                     std::chrono::steady_clock::now() - walk_start)
                                                     .count(),
                                                 1e-9)},
        {"budget_mb", a.budget_mb},
        {"reader_mb_s", a.reader_mb_s},
        {"trio_distance_ratio", sum_best > 0 ? sum_used / sum_best : 1.0},
        {"mean_trio_distance_m", sum_used / std::max<double>(views.size(), 1)},
        {"mean_trio_distance_all_m", sum_best / std::max<double>(views.size(), 1)},
        {"frames_without_images", failed},
        {"bytes_read", st.bytes_read},
        {"nodes_fetched", st.nodes_fetched},
        {"nodes_evicted", st.nodes_evicted},
        {"load_errors", st.load_errors}};
  }
  {
    std::ofstream fjson(fs::path(a.out) / "frames.json");
    fjson << nlohmann::json{{"format", "soi-render"},
                            {"format_version", 1},
                            {"summary", summary},
                            {"frames", frames_json}}
                 .dump(2)
          << "\n";
    if (!fjson)
      Fail(kCommand, kExitOutputError,
           "cannot write " + (fs::path(a.out) / "frames.json").string());
  }
  std::printf(
      "wrote %zu frames to %s (%zu outside the capture hull, clamped; %zu without images)\n",
      views.size(), a.out.c_str(), clamped, failed);
  if (truth_renderer)
    std::printf(
        "against the true images (%zu frames inside the hull): mean PSNR %.2f dB, SSIM %.3f\n",
        psnrs.size(), mean(psnrs), mean(ssims));
}

}  // namespace

void RegisterRenderCommands(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  CLI::App* cmd =
      app.add_subcommand("render", "Render novel views along a path (docs/reconstruction.md)");
  cmd->add_option("run", a->run, "A container (.soi, from soi compress) or a capture dataset")
      ->required();
  cmd->add_option("--path", a->path, "Scene name/file (its walk_path) or a path file (.csv, .yaml)")
      ->required();
  cmd->add_option("--out", a->out, "Output directory (frame_NNNNN.png, index.html)")->required();
  cmd->add_option("--method", a->method, "nearest, blend or proxy (default proxy)");
  cmd->add_option("--view", a->view, "omni, cylindrical or planar (default omni)");
  cmd->add_option("--size", a->size, "Output size WxH (default 512x512)");
  cmd->add_option("--fov", a->fov, "Planar view: horizontal field of view, degrees (default 60)");
  cmd->add_option("--pitch", a->pitch, "Planar view: tilt above the horizon, degrees");
  cmd->add_option("--poses", a->poses, "Poses from a bundle.json (default: live poses)");
  cmd->add_option("--truth-log", a->truth, "Poses from a soi-sim truth log CSV");
  cmd->add_option("--scene", a->scene, "Scene whose proxy to use when PATH is a path file");
  cmd->add_option("--step", a->step, "Metres between frames along the path (default 0.05)");
  cmd->add_option("--threads", a->threads, "Renderer threads (default 2)");
  cmd->add_flag("--truth", a->truth_images,
                "also render the simulator's true image of each frame and score against it");
  cmd->add_option("--budget-mb", a->budget_mb, "container: the cut's memory for decoded images")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--reader-mb-s", a->reader_mb_s, "container: the reader's bandwidth (MB/s)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--speed", a->speed, "walking speed for the prefetcher's prediction (m/s)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--real-time", a->real_time,
                "container: walk at --speed in real time (a frame every step/speed seconds) and "
                "use what the cut holds then, as the viewer does; default: wait for the cut");
  cmd->callback([a] { Run(*a); });
}

}  // namespace soi::cli
