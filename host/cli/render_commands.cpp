// `soi render SEA.soi|RUN --path PATH --out DIR [--method nearest|blend|proxy|feature
// [--features FILE]] [--view
// omni|cylindrical|planar] [--size WxH] [--fov DEG] [--poses bundle.json | --truth-log
// truth.csv] [--scene SCENE] [--step M] [--truth]`: novel views along a path
// (docs/reconstruction.md), as numbered PNGs, frames.json and an HTML page showing them.
// SEA.soi (from `soi compress`; or a published sea, its directory or URL: docs/serving.md) is
// read through the prefetcher's cut over a bandwidth-limited reader (HTTP ranges for a URL), each
// frame waiting for the cut to catch up (docs/prefetching.md); RUN is a capture dataset read
// directly. --truth also renders the simulator's true image of every frame and scores the
// reconstruction against it. The work is host/novel_view's controller; this parses the flags, hands
// it the truth (the log's poses, the simulator's truth renderer) and prints.
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "soi/host/novel_view/controller.hpp"
#include "soi/hw_sim/truth/truth_renderer.hpp"
#include "truth_log.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "render";  // Fail's prefix: "soi render: ..."

struct RenderArgs {
  novel_view::RenderRunOptions o;
  std::string truth_log, truth_frame;
  bool truth_images = false;
};

// The simulator's truth renderer behind the controller's true-image function: created for the
// scene once, then called for every frame.
novel_view::TrueImageFn TrueImages(std::shared_ptr<sim::TruthRenderer> renderer, int threads) {
  return [renderer = std::move(renderer), threads](const camera::CameraModel& camera,
                                                   const geom::SE3d& T_world_camera,
                                                   novel_view::TrueImage* out) {
    sim::TruthSettings settings;
    settings.threads = threads;
    sim::TruthImage truth;
    SOI_RETURN_IF_ERROR(renderer->Render(camera, T_world_camera, settings, &truth));
    out->rgb = std::move(truth.rgb);
    out->seen = std::move(truth.seen);
    return Status::Ok();
  };
}

void Run(RenderArgs& a) {
  if (!a.o.poses.empty() && !a.truth_log.empty())
    Fail(kCommand, kExitUsage, "give --poses or --truth-log, not both");
  std::vector<TruthSample> truth;
  if (!a.truth_log.empty()) {
    auto t = ReadTruthLog(a.truth_log);
    if (!t.ok()) Fail(kCommand, kExitCannotOpen, t.status().ToString());
    truth = std::move(*t);
    a.o.true_pose = [&truth](double t_s) {
      const TruthSample s = TruthAt(truth, t_s);
      return novel_view::TruePose{s.x, s.y, s.yaw};
    };
  }
  if (!a.truth_frame.empty()) {
    double x = 0, y = 0, yaw_deg = 0;
    char c1 = 0, c2 = 0;
    std::istringstream in(a.truth_frame);
    if (!a.truth_images || !(in >> x >> c1 >> y >> c2 >> yaw_deg) || c1 != ',' || c2 != ',' ||
        !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(yaw_deg)) {
      Fail(kCommand, kExitUsage,
           "--truth-frame " + a.truth_frame + ": expected X,Y,YAW_DEG (with --truth)");
    }
    a.o.truth_from_map = geom::LiftToSE3(geom::SE2d{x, y, yaw_deg * M_PI / 180}, 0.0);
  }
  if (a.truth_images) {
    const int threads = a.o.threads;
    a.o.true_images = [threads](const scene::Scene& scene) -> Result<novel_view::TrueImageFn> {
      SOI_ASSIGN_OR_RETURN(std::shared_ptr<sim::TruthRenderer> r,
                           sim::TruthRenderer::Create(scene));
      return TrueImages(std::move(r), threads);
    };
  }
  auto s = novel_view::RunRender(a.o);
  if (!s.ok()) Fail(kCommand, ExitCodeFor(s.status()), s.status().message());
  std::printf(
      "wrote %zu frames to %s (%zu outside the capture hull, clamped; %zu without images)\n",
      s->frames, a.o.out.c_str(), s->outside_hull, s->without_images);
  if (!s->first_failure.empty())
    std::printf("the first frame without images failed with: %s\n", s->first_failure.c_str());
  if (s->scored)
    std::printf(
        "against the true images (%zu frames inside the hull): mean PSNR %.2f dB, SSIM %.3f\n",
        s->truth_frames_scored, s->mean_psnr_db, s->mean_ssim);
  if (s->scored && a.o.truth_from_map)
    std::printf("  in the map's frame (its datum taken out); in the world's frame %.2f dB\n",
                s->mean_psnr_db_world_frame);
}

}  // namespace

void RegisterRenderCommands(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  novel_view::RenderRunOptions& o = a->o;
  CLI::App* cmd =
      app.add_subcommand("render", "Render novel views along a path (docs/reconstruction.md)");
  cmd->add_option("run", o.input,
                  "A container (.soi, from soi compress), a published sea (its directory or "
                  "http(s) URL, soi sea publish) or a capture dataset")
      ->required();
  cmd->add_option("--path", o.path, "Scene name/file (its walk_path) or a path file (.csv, .yaml)")
      ->required();
  cmd->add_option("--out", o.out, "Output directory (frame_NNNNN.png, index.html)")->required();
  cmd->add_option("--method", o.method, "nearest, blend, proxy or feature (default proxy)");
  cmd->add_option("--features", o.features,
                  "method feature: the run's features file (soi features)");
  cmd->add_option("--view", o.view, "omni, cylindrical or planar (default omni)");
  cmd->add_option("--size", o.size, "Output size WxH (default 512x512)");
  cmd->add_option("--fov", o.fov_deg,
                  "Planar view: horizontal field of view, degrees (default 60)");
  cmd->add_option("--pitch", o.pitch_deg, "Planar view: tilt above the horizon, degrees");
  cmd->add_option("--poses", o.poses, "Poses from a bundle.json (default: live poses)");
  cmd->add_option("--truth-log", a->truth_log, "Poses from a soi-sim truth log CSV");
  cmd->add_option("--scene", o.scene, "Scene whose proxy to use when PATH is a path file");
  cmd->add_option("--step", o.step_m, "Metres between frames along the path (default 0.05)");
  cmd->add_option("--threads", o.threads, "Renderer threads (default 2)");
  cmd->add_flag("--truth", a->truth_images,
                "also render the simulator's true image of each frame and score against it");
  cmd->add_option("--truth-frame", a->truth_frame,
                  "score in the map's frame: X,Y,YAW_DEG, where the map frame lies in the world "
                  "(soi eval poses --json: map_to_truth); the world-frame score stays beside it");
  cmd->add_option("--budget-mb", o.budget_mb, "container: the cut's memory for decoded images")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--reader-mb-s", o.reader_mb_s, "container: the reader's bandwidth (MB/s)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--speed", o.speed_m_s, "walking speed for the prefetcher's prediction (m/s)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--real-time", o.real_time,
                "container: walk at --speed in real time (a frame every step/speed seconds) and "
                "use what the cut holds then, as the viewer does; default: wait for the cut");
  cmd->callback([a] { Run(*a); });
}

}  // namespace soi::cli
