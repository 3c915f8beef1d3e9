// `soi spacetime DIR --out OUT`: free-viewpoint, free-time video from a multi-video capture of
// unsynchronised cameras (spacetime tetrahedra, docs/spacetime.md). It measures the cameras'
// time offsets from their audio, builds the navigation space, estimates the correspondence
// fields and the colour correction, renders a trajectory to a video, and writes report.txt and
// spacetime.json. When DIR has truth/ (soi-sim multi-video's), the offsets, the colours and the
// novel (view, time) probes are scored against it, beside the nearest-frame and cross-fade
// baselines, with pictures (probes/*.png, index.html).
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/core/stats.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/media/video_file.hpp"
#include "soi/host/eval/spacetime_score.hpp"
#include "soi/host/report/html.hpp"
#include "soi/host/spacetime/capture.hpp"
#include "soi/host/spacetime/trajectory.hpp"
#include "soi/host/viewer/spacetime_view.hpp"

namespace soi::cli {
namespace {

namespace fs = std::filesystem;
namespace st = soi::spacetime;
constexpr const char* kCommand = "spacetime";

struct SpacetimeArgs {
  std::string dir, out, preset = "medium", collision = "disparity", trajectory, offsets, align;
  double flow_scale = 0, frames_per_unit = 1.0;
  int max_frames = 0, dimension = 0;
  bool no_colour = false, no_divergence = false, no_video = false, fields_in_memory = false;
  // The interactive viewer instead of the figures and the video.
  bool view = false, play = false;
  std::string script, screenshot;
  std::int64_t frames = 0;
};

// Exit code when no window can be opened (as `soi walk`).
constexpr int kExitNoDisplay = 7;

void RunView(const SpacetimeArgs& a, const st::SpacetimeCapture& c) {
  viewer::SpacetimeViewOptions vo;
  vo.play = a.play;
  vo.frames = a.frames;
  vo.screenshot = a.screenshot;
  if (!a.screenshot.empty() && a.frames <= 0)
    Fail(kCommand, kExitUsage, "--screenshot needs --frames N");
  if (!a.script.empty()) {
    auto events = viewer::LoadScript(a.script);
    if (!events.ok()) Fail(kCommand, kExitCannotOpen, events.status().ToString());
    vo.script = std::move(*events);
    vo.fixed_dt_s = 1.0 / c.fps();
  }
  Result<viewer::SpacetimeViewSummary> s = viewer::RunSpacetimeView(c, vo);
  if (!s.ok())
    Fail(kCommand,
         s.status().code() == StatusCode::kUnavailable ? kExitNoDisplay : kExitOutputError,
         s.status().ToString());
  std::printf(
      "soi spacetime: viewed %lld frames, %.1f ms a render, last point u %.3f v %.3f t %.4f s\n",
      static_cast<long long>(s->frames), s->mean_render_ms, s->last.u, s->last.v, s->last.time_s);
}

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Status WriteRgb(const fs::path& p, const cv::Mat& rgb) {
  SOI_ASSIGN_OR_RETURN(image::ConstImageView v, image::ViewOfMat(rgb));
  return image::WritePng(p, v);
}

void Run(const SpacetimeArgs& a) {
  st::CaptureOptions co;
  co.flow.preset = a.preset;
  co.flow.scale = a.flow_scale;
  if (!a.fields_in_memory) co.flow.store = fs::path(a.out) / "fields.bin";
  co.navigation.frames_per_unit = a.frames_per_unit;
  co.navigation.manifold_dimension = a.dimension;
  co.colour_correction = !a.no_colour;
  co.max_frames = a.max_frames;
  if (Status s = co.flow.Validate(); !s.ok()) Fail(kCommand, kExitUsage, s.message());
  if (!a.align.empty()) {
    double x = 0, y = 0;
    char tail = 0;
    if (std::sscanf(a.align.c_str(), "%lf,%lf%c", &x, &y, &tail) != 2)
      Fail(kCommand, kExitUsage, "--align " + a.align + ": expected X,Y (reference image pixels)");
    co.align_point = geom::Vec2d(x, y);
  }
  if (!a.offsets.empty()) {
    std::vector<double> v;
    std::stringstream ss(a.offsets);
    for (std::string item; std::getline(ss, item, ',');) {
      char* end = nullptr;
      v.push_back(std::strtod(item.c_str(), &end));
      if (end == item.c_str() || *end != '\0')
        Fail(kCommand, kExitUsage, "--offsets: '" + item + "' is not a number of seconds");
    }
    co.offsets = v;
  }
  st::SpacetimeRenderOptions ro;
  if (a.collision == "fastest") {
    ro.collision = st::CollisionRule::kFastest;
  } else if (a.collision != "disparity") {
    Fail(kCommand, kExitUsage, "--collision: expected disparity or fastest, got " + a.collision);
  }
  ro.divergence_weights = !a.no_divergence;
  ro.colour_correction = !a.no_colour;
  std::error_code ec;
  fs::create_directories(fs::path(a.out) / "probes", ec);
  if (ec) Fail(kCommand, kExitOutputError, "cannot create " + a.out + ": " + ec.message());

  std::optional<ProgressReporter> progress;
  std::string stage;
  Result<std::unique_ptr<st::SpacetimeCapture>> cap =
      st::SpacetimeCapture::Load(a.dir, co, [&](const std::string& s, int done, int total) {
        if (s != stage) {
          if (progress) progress->Finish();
          progress.emplace(s, total);
          stage = s;
        }
        progress->Set(done);
      });
  if (progress) progress->Finish();
  if (!cap.ok()) Fail(kCommand, ExitCodeFor(cap.status()), cap.status().message());
  const st::SpacetimeCapture& c = **cap;
  if (a.view) {
    std::printf("%s", c.Summary().c_str());
    RunView(a, c);
    return;
  }
  std::string report = c.Summary();
  std::printf("%s", report.c_str());
  nlohmann::json doc = {{"cameras", nlohmann::json::array()},
                        {"navigation", c.space().Describe()},
                        {"fields", c.fields().Summary()},
                        {"times_s",
                         {{"decode", c.times().decode_s},
                          {"offsets", c.times().sync_s},
                          {"navigation", c.times().navigation_s},
                          {"fields", c.times().flow_s},
                          {"colour", c.times().colour_s}}},
                        {"seconds_per_edge", c.fields().seconds_per_edge()}};
  for (std::size_t i = 0; i < c.rig().cameras.size(); ++i) {
    const st::TimeOffset& t = c.sync().offsets[i];
    nlohmann::json cj = {{"name", t.camera},
                         {"offset_s", t.offset_s},
                         {"sigma_s", t.sigma_s},
                         {"ambiguous", t.ambiguous},
                         {"u", c.space().camera_coords(static_cast<int>(i)).x()},
                         {"v", c.space().camera_coords(static_cast<int>(i)).y()}};
    if (c.colours()) {
      cj["gain"] = c.colours()->cameras[i].gain;
      cj["colour_offset"] = c.colours()->cameras[i].offset;
    }
    cj["pan_px"] = {c.pans()[i].x(), c.pans()[i].y()};
    doc["cameras"].push_back(cj);
  }
  const st::SpacetimeRenderer renderer = c.renderer();

  // Scoring against the simulator's truth, when the capture has it.
  std::string html;
  Result<eval::SpacetimeTruth> truth = eval::LoadSpacetimeTruth(a.dir);
  if (truth.ok()) {
    const eval::OffsetScore os = eval::ScoreOffsets(c.sync(), *truth);
    std::string s = fmt::format(
        "scored against the simulator's truth:\n  time offsets: RMS error {:.3f} ms, max {:.3f} "
        "ms ({} of {} cameras within 3 sigma of their stated uncertainty)\n",
        1e3 * os.rms_s, 1e3 * os.max_s, os.within_3_sigma, c.rig().cameras.size() - 1);
    doc["score"]["offset_rms_s"] = os.rms_s;
    doc["score"]["offset_max_s"] = os.max_s;
    if (c.colours()) {
      const eval::ColourScore cs = eval::ScoreColours(*c.colours(), *truth);
      s += fmt::format(
          "  colour correction: {:.2f} levels from the true correction (uncorrected {:.2f}); "
          "RANSAC inliers {:.1f} %\n",
          cs.error_levels, cs.uncorrected_levels, 100 * c.colours()->inlier_rate);
      doc["score"]["colour_error_levels"] = cs.error_levels;
      doc["score"]["colour_uncorrected_levels"] = cs.uncorrected_levels;
    }
    Result<eval::ProbeScores> ps = eval::ScoreSpacetimeProbes(c, *truth, ro, true);
    if (!ps.ok()) Fail(kCommand, kExitCorrupt, ps.status().message());
    nlohmann::json probes = nlohmann::json::array();
    for (std::size_t k = 0; k < ps->db.size(); ++k) {
      const std::string name = fmt::format("probe_{:03d}.png", k);
      if (Status w = WriteRgb(fs::path(a.out) / "probes" / name, ps->pictures[k]); !w.ok())
        Fail(kCommand, kExitOutputError, w.ToString());
      html += fmt::format("<p>probe {}: {:.2f} / {:.2f} / {:.2f} dB</p>\n", k, ps->db[k][0],
                          ps->db[k][1], ps->db[k][2]) +
              report::ImageTag("probes/" + name, "truth | spacetime | nearest | cross-fade");
      probes.push_back({{"image", name},
                        {"spacetime_db", ps->db[k][0]},
                        {"nearest_db", ps->db[k][1]},
                        {"cross_fade_db", ps->db[k][2]}});
    }
    if (!ps->db.empty()) {
      s += fmt::format(
          "  novel (view, time) probes ({}): spacetime tetrahedra {:.2f} dB, nearest frame {:.2f} "
          "dB, cross-fade {:.2f} dB; spacetime best on {} of {}; {:.1f} / {:.1f} / {:.1f} ms a "
          "frame\n",
          ps->db.size(), ps->mean_db[0], ps->mean_db[1], ps->mean_db[2], ps->spacetime_best,
          ps->db.size(), ps->mean_ms[0], ps->mean_ms[1], ps->mean_ms[2]);
      doc["score"]["probes"] = probes;
      doc["score"]["mean_db"] = {{"spacetime", ps->mean_db[0]},
                                 {"nearest", ps->mean_db[1]},
                                 {"cross_fade", ps->mean_db[2]}};
    }
    std::printf("%s", s.c_str());
    report += s;
  } else if (truth.status().code() != StatusCode::kNotFound) {
    Fail(kCommand, kExitCorrupt, truth.status().message());
  }

  // The trajectory, rendered to a video.
  if (!a.no_video) {
    st::Trajectory tr;
    if (!a.trajectory.empty()) {
      Result<st::Trajectory> t = st::LoadTrajectory(a.trajectory);
      if (!t.ok()) Fail(kCommand, kExitCannotOpen, t.status().message());
      tr = *t;
    } else {
      tr = st::DefaultTrajectory(c.space(), c.fps());
    }
    (void)report::WriteTextFile(fs::path(a.out) / "trajectory.json", st::TrajectoryToJson(tr));
    const std::vector<st::NavPoint> path = tr.Sample();
    std::optional<media::VideoWriter> video;
    ProgressReporter vp("trajectory", static_cast<std::int64_t>(path.size()));
    double render_ms = 0;
    int clamped = 0;
    for (const st::NavPoint& p : path) {
      const auto t0 = std::chrono::steady_clock::now();
      Result<st::SpacetimeFrame> f = renderer.Render(p, ro);
      render_ms += Ms(t0);
      if (!f.ok()) Fail(kCommand, kExitCorrupt, f.status().message());
      clamped += f->where.clamped;
      if (!video) {
        Result<media::VideoWriter> w = media::VideoWriter::Open(fs::path(a.out) / "spacetime.mp4",
                                                                f->rgb.cols, f->rgb.rows, tr.fps);
        if (!w.ok()) Fail(kCommand, kExitOutputError, w.status().message());
        video.emplace(std::move(*w));
      }
      Result<image::Image> img = image::Image::FromMat(f->rgb);
      if (!img.ok()) Fail(kCommand, kExitOutputError, img.status().message());
      if (Status s = video->Write(*img); !s.ok()) Fail(kCommand, kExitOutputError, s.message());
      vp.Add();
    }
    vp.Finish();
    if (video) {
      if (Status s = video->Finish(); !s.ok()) Fail(kCommand, kExitOutputError, s.message());
    }
    const std::string s = fmt::format(
        "trajectory: {} frames rendered in {:.1f} ms each ({:.1f} fps on this machine), {} "
        "clamped to the hull -> {}/spacetime.mp4\n",
        path.size(), render_ms / std::max<std::size_t>(1, path.size()),
        1e3 * static_cast<double>(path.size()) / std::max(1e-9, render_ms), clamped, a.out);
    std::printf("%s", s.c_str());
    report += s;
    doc["trajectory"] = {{"frames", path.size()},
                         {"ms_per_frame", render_ms / std::max<std::size_t>(1, path.size())},
                         {"clamped", clamped}};
  }
  if (Status s = report::WriteTextFile(fs::path(a.out) / "report.txt", report); !s.ok())
    Fail(kCommand, kExitOutputError, s.ToString());
  if (Status s = report::WriteTextFile(fs::path(a.out) / "spacetime.json", doc.dump(2) + "\n");
      !s.ok())
    Fail(kCommand, kExitOutputError, s.ToString());
  if (Status s = report::WriteTextFile(
          fs::path(a.out) / "index.html",
          report::HtmlPage("soi spacetime: " + c.rig().scene,
                           "<pre>" + report::HtmlEscape(report) + "</pre>\n" + html,
                           "img{max-width:100%;margin:2px}"));
      !s.ok())
    Fail(kCommand, kExitOutputError, s.ToString());
  std::printf("wrote %s/report.txt, spacetime.json and index.html\n", a.out.c_str());
}

}  // namespace

void RegisterSpacetimeCommands(CLI::App& app) {
  auto a = std::make_shared<SpacetimeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "spacetime",
      "Free-viewpoint, free-time video from unsynchronised cameras (spacetime tetrahedra, "
      "docs/spacetime.md)");
  cmd->add_option("dir", a->dir, "Multi-video capture directory (rig.json, videos/)")->required();
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->add_option("--preset", a->preset, "DIS optical flow preset: ultrafast, fast, medium");
  cmd->add_option("--flow-scale", a->flow_scale,
                  "Flow resolution over the frames' (0, 1]; 0: at most 480 px wide");
  cmd->add_option("--frames-per-unit", a->frames_per_unit,
                  "Frame periods in one unit of the time axis (one camera step is one unit)");
  cmd->add_option("--dimension", a->dimension, "Camera manifold dimension 1 or 2 (0: from rig)");
  cmd->add_option("--collision", a->collision, "disparity (default) or fastest");
  cmd->add_option("--offsets", a->offsets, "Time offsets a,b,c,... (s) instead of the audio's");
  cmd->add_option("--align", a->align,
                  "Pan every camera so that this point X,Y of the reference image coincides");
  cmd->add_option("--trajectory", a->trajectory, "Trajectory file (default: a built-in tour)");
  cmd->add_option("--max-frames", a->max_frames, "Frames per camera to use (0: all)");
  cmd->add_flag("--no-colour", a->no_colour, "No colour correction");
  cmd->add_flag("--no-divergence", a->no_divergence, "No divergence-based weights");
  cmd->add_flag("--no-video", a->no_video, "Do not render the trajectory");
  cmd->add_flag("--fields-in-memory", a->fields_in_memory,
                "Keep the correspondence fields in memory, not in OUT/fields.bin");
  cmd->add_flag("--view", a->view,
                "Open the interactive viewer (drag: view, wheel: time, space: play) instead");
  cmd->add_flag("--play", a->play, "Viewer: start playing (slow motion)");
  cmd->add_option("--script", a->script, "Viewer: scripted input (drag DX DY, wheel N by frame)");
  cmd->add_option("--frames", a->frames, "Viewer: quit after N frames");
  cmd->add_option("--screenshot", a->screenshot, "Viewer: the last frame as PNG (with --frames)");
  cmd->callback([a] { Run(*a); });
}

}  // namespace soi::cli
