// `soi walk SEA_OR_RUN [--size WxH] [--fov DEG] [--pitch DEG] [--headless --path PATH --out
// DIR|FILE.mp4] [--record PATH] [--script FILE --frames N --screenshot FILE] [--budget-mb N]
// [--reader-mb-s R]`: the walkthrough viewer (docs/viewer.md). Views come from a compressed sea
// (SEA.soi) through the prefetcher's cut, or from the capture dataset of a run (host/viewer).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "soi/common/scene/find.hpp"
#include "soi/host/viewer/view_source.hpp"
#include "soi/host/viewer/walk.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "walk";  // Fail's prefix: "soi walk: ..."

// Exit code when no window can be opened, so scripts (and the screenshot test) can tell a
// missing display from a failure.
constexpr int kExitNoDisplay = 7;

struct WalkArgs {
  std::string input, size = "640x480", scene, path, out, record, script, screenshot, features;
  double fov = 60, fps = 30, speed = 0.5, pitch = -20;
  double budget_mb = 256, reader_mb_s = 40, wait_idle = -1;
  bool headless = false;
  std::int64_t frames = 0;
  int cache = 24;
};

void ParseSize(const std::string& s, int* w, int* h) {
  char x = 0;
  std::istringstream in(s);
  if (!(in >> *w >> x >> *h) || x != 'x' || !in.eof() || *w < 8 || *h < 8 || *w > 8192 || *h > 8192)
    Fail(kCommand, kExitUsage, "--size '" + s + "': expected WxH with each side in [8, 8192]");
}

void Run(const WalkArgs& a) {
  int w = 0, h = 0;
  ParseSize(a.size, &w, &h);
  viewer::SourceOptions so;
  if (!a.scene.empty()) {
    auto scene_file = scene::FindScene(a.scene);
    if (!scene_file.ok())
      Fail(kCommand, kExitCannotOpen, "--scene: " + scene_file.status().message());
    so.capture.scene = *scene_file;
    so.sea.scene = *scene_file;
  }
  so.capture.cache_images = static_cast<std::size_t>(a.cache);
  so.capture.features = a.features;
  so.sea.budget_mb = a.budget_mb;
  so.sea.reader_mb_s = a.reader_mb_s;
  // Headless and scripted frames wait for the cut to catch up (reproducible); a walk by hand
  // draws from whatever the cut holds.
  so.sea.wait_idle_s = a.wait_idle >= 0 ? a.wait_idle : a.headless || !a.script.empty() ? 10 : 0;
  auto source = viewer::OpenViewSource(a.input, so);
  if (!source.ok()) Fail(kCommand, kExitCannotOpen, source.status().ToString());
  std::fprintf(stderr, "soi walk: %s\n", (*source)->Describe().c_str());
  if (a.headless) {
    if (a.path.empty() || a.out.empty())
      Fail(kCommand, kExitUsage, "--headless needs --path and --out");
    // A built-in scene's name stands for its file (its walk_path), as for `soi render --path`.
    auto path_file = scene::FindScene(a.path);
    if (!path_file.ok()) Fail(kCommand, kExitCannotOpen, "--path: " + path_file.status().message());
    auto path = viewer::ReadPath(*path_file, a.fps, a.fov, a.pitch);
    if (!path.ok()) Fail(kCommand, kExitCannotOpen, path.status().ToString());
    viewer::HeadlessOptions ho;
    ho.width = w;
    ho.height = h;
    ho.fps = a.fps;
    auto summary = viewer::RenderPath(**source, *path, ho, a.out);
    if (!summary.ok()) Fail(kCommand, kExitOutputError, summary.status().ToString());
    std::printf("soi walk: %zu frames -> %s, %zu outside the capture hull, %.1f%% covered\n",
                summary->frames, a.out.c_str(), summary->clamped, 100.0 * summary->mean_covered);
    if (const auto& p = summary->prefetch) {
      std::printf(
          "soi walk: prefetcher: %llu nodes fetched (%.2f MB read), %llu evicted, %llu load "
          "errors, "
          "cut %.1f of %.0f MB; %zu frames degraded\n",
          static_cast<unsigned long long>(p->nodes_fetched), p->bytes_read / 1e6,
          static_cast<unsigned long long>(p->nodes_evicted),
          static_cast<unsigned long long>(p->load_errors), p->cached_bytes / 1e6,
          p->budget_bytes / 1e6, summary->degraded);
      if (!p->last_error.empty())
        std::printf("soi walk: last load error: %s\n", p->last_error.c_str());
    }
    return;
  }
  viewer::InteractiveOptions io;
  io.width = w;
  io.height = h;
  io.fov_deg = a.fov;
  io.pitch_deg = a.pitch;
  io.walk.speed_m_s = a.speed;
  io.record = a.record;
  io.screenshot = a.screenshot;
  io.frames = a.frames;
  if (!a.script.empty()) {
    auto events = viewer::LoadScript(a.script);
    if (!events.ok()) Fail(kCommand, kExitCannotOpen, events.status().ToString());
    io.script = std::move(*events);
    io.fixed_dt_s = 1.0 / a.fps;
  }
  if (!a.screenshot.empty() && a.frames <= 0)
    Fail(kCommand, kExitUsage, "--screenshot needs --frames N");
  auto summary = viewer::RunInteractive(**source, io);
  if (!summary.ok()) {
    Fail(kCommand,
         summary.status().code() == StatusCode::kUnavailable ? kExitNoDisplay : kExitOutputError,
         summary.status().ToString());
  }
  const viewer::ViewerPose& p = summary->last_pose;
  std::printf(
      "soi walk: %lld frames, %.1f fps, last pose x %.4f y %.4f yaw %.3f pitch %.3f "
      "fov %.2f\n",
      static_cast<long long>(summary->frames), summary->mean_fps, p.x, p.y, p.yaw_deg, p.pitch_deg,
      p.fov_deg);
}

}  // namespace

void RegisterWalkCommands(CLI::App& app) {
  auto a = std::make_shared<WalkArgs>();
  CLI::App* c =
      app.add_subcommand("walk", "walk through a sea or a captured run (window or headless)");
  c->add_option("SEA_OR_RUN", a->input,
                "compressed sea (.soi, from soi compress), published sea (its directory or http(s) "
                "URL, soi sea publish), run directory (RUN/dataset) or capture dataset")
      ->required();
  c->add_option("--pitch", a->pitch,
                "start pitch, and a path's without one (degrees, up positive; the mirror sees "
                "below its horizon)")
      ->check(CLI::Range(-89.0, 89.0));
  c->add_option("--budget-mb", a->budget_mb, "sea: the cut's memory for decoded images (MB)")
      ->check(CLI::PositiveNumber);
  c->add_option("--reader-mb-s", a->reader_mb_s, "sea: the reader's bandwidth (MB/s)")
      ->check(CLI::PositiveNumber);
  c->add_option("--wait-idle", a->wait_idle,
                "sea: seconds each frame waits for the cut to catch up (default 10 headless or "
                "scripted, 0 by hand)")
      ->check(CLI::Range(0.0, 600.0));
  c->add_option("--size", a->size, "view size WxH (pixels)");
  c->add_option("--fov", a->fov, "horizontal field of view (degrees)")->check(CLI::Range(1, 179));
  c->add_option("--scene", a->scene,
                "scene name or file (default: the dataset's floor_plan.scene_file)");
  c->add_flag("--headless", a->headless, "render --path to --out without a window");
  c->add_option(
      "--path", a->path,
      "path to render: CSV (as --record writes), YAML walk_path, or a built-in scene's name");
  c->add_option("--out", a->out, "headless output: a directory of PNGs or a .mp4/.mkv/.webm");
  c->add_option("--fps", a->fps, "video frame rate, YAML path sampling, script time step")
      ->check(CLI::Range(1.0, 240.0));
  c->add_option("--record", a->record, "write the walked path (CSV) on exit (R toggles)");
  c->add_option("--speed", a->speed, "walking speed (m/s)")->check(CLI::Range(0.05, 5.0));
  c->add_option("--script", a->script, "scripted input: FRAME EVENT ARGS per line");
  c->add_option("--frames", a->frames, "quit after N frames")->check(CLI::NonNegativeNumber);
  c->add_option("--screenshot", a->screenshot, "PNG of the window's last frame");
  c->add_option("--cache", a->cache, "decoded images kept in memory")->check(CLI::Range(3, 100000));
  c->add_option(
      "--features", a->features,
      "run: the feature warp through this features file (soi features, docs/features.md)");
  c->callback([a] { Run(*a); });
}

}  // namespace soi::cli
