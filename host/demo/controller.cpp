// RunDemo: the simulator and the cart daemon as processes, the capture run driven over the cart
// API, each host stage as a `soi` subcommand; figures.json and report.html from their outputs.
#include "soi/host/demo/controller.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <utility>

#include "soi/cart/api/api_client.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/scene/find.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/common/scene/stages.hpp"
#include "soi/host/demo/process.hpp"
#include "soi/host/report/html.hpp"

namespace soi::demo {
namespace {

namespace fs = std::filesystem;
namespace pb = ::soi::v1::cart;
using Clock = std::chrono::steady_clock;

void Say(const std::function<void(std::string_view)>& to, const std::string& line) {
  if (to) to(line);
}

// The demo's own state: where things are, what ran, how long it took.
class Demo {
 public:
  Demo(const DemoRunOptions& o, fs::path out, fs::path soi, fs::path sim, fs::path cartd)
      : o_(o),
        out_(std::move(out)),
        soi_(std::move(soi)),
        sim_exe_(std::move(sim)),
        cartd_exe_(std::move(cartd)) {}

  // Runs `body`, telling its banner and time; the body returns its result line.
  template <typename Body>
  Status Stage(const std::string& name, Body body) {
    ++stage_;
    Say(o_.print, "== " + std::to_string(stage_) + "/" + std::to_string(stage_count_) + " " + name);
    const auto t0 = Clock::now();
    Result<std::string> result = body();
    if (!result.ok()) return result.status();
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    char took[32];
    std::snprintf(took, sizeof(took), " (%.0f s)", s);
    Say(o_.print, "   " + *result + took);
    times_.push_back({name, s, *result});
    return Status::Ok();
  }

  // Runs `soi ARGS...`: stdout to OUT/logs/<log>.out, stderr (its progress) to the terminal.
  // Fails when the stage fails, naming the command and its output file.
  Status RunSoi(const std::string& log, const std::vector<std::string>& args) const {
    const fs::path out = out_ / "logs" / (log + ".out");
    Result<int> rc = RunToEnd(soi_, args, out, "");
    std::string line = "soi";
    for (const std::string& a : args) line += " " + a;
    if (!rc.ok()) return IoError(line + ": " + rc.status().message());
    if (*rc != 0)
      return Internal("'" + line + "' failed (exit " + std::to_string(*rc) + "); see " +
                      out.string());
    return Status::Ok();
  }

  const DemoRunOptions& o_;
  fs::path out_, soi_, sim_exe_, cartd_exe_;
  int stage_ = 0, stage_count_ = 0;
  std::vector<DemoStage> times_;
};

std::string ReadFile(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

Result<nlohmann::json> ReadJson(const fs::path& p) {
  std::ifstream f(p);
  if (!f) return IoError("cannot read " + p.string());
  try {
    return nlohmann::json::parse(f);
  } catch (const nlohmann::json::exception& e) {
    return Corrupt(p.string() + ": " + e.what());
  }
}

Result<pb::Reply> Call(cart::api::ApiClient& c, pb::Request req, const char* what) {
  Result<pb::Reply> r = c.Call(std::move(req));
  if (!r.ok()) return Status(r.status().code(), std::string(what) + ": " + r.status().message());
  return r;
}

// Drives the zigzag run to its end as an operator would: a safety stop (a Modbus transaction
// lost on a busy machine, say) is cleared, the drive re-armed and enabled, and the run resumed
// from its last covered row, as long as that makes progress. Returns the final status.
// `margin_m`: extra wall clearance of the rows (0: the cart's default).
// `speed_m_s`: along the rows (0: the cart's configured speed).
Result<pb::Status> CaptureRun(cart::api::ApiClient& c, const std::string& run_name, double spacing,
                              double margin_m, const DemoRunOptions& o,
                              const std::vector<scene::DenseCaptureArea>& dense = {},
                              double speed_m_s = 0) {
  pb::Request acquire;
  acquire.mutable_acquire_control()->set_force(false);
  SOI_RETURN_IF_ERROR(Call(c, acquire, "acquire control").status());
  pb::Request enable;
  enable.mutable_enable();
  SOI_RETURN_IF_ERROR(Call(c, enable, "enable").status());
  pb::Request start;
  start.mutable_start_run()->set_run_name(run_name);
  start.mutable_start_run()->mutable_zigzag()->set_row_spacing_m(spacing);
  start.mutable_start_run()->mutable_zigzag()->set_margin_m(margin_m);
  start.mutable_start_run()->mutable_zigzag()->set_speed_m_s(speed_m_s);
  for (const scene::DenseCaptureArea& d : dense) {
    pb::DenseArea* a = start.mutable_start_run()->mutable_zigzag()->add_dense_areas();
    a->set_name(d.name);
    a->set_row_spacing_m(d.row_spacing);
    for (const geom::Vec2d& p : d.area) {
      a->add_xy(p.x());
      a->add_xy(p.y());
    }
  }
  SOI_RETURN_IF_ERROR(Call(c, start, "start run").status());
  int recoveries = 0;
  std::uint32_t rows_at_recovery = 0;
  std::unique_ptr<ProgressReporter> rows;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    Result<pb::Status> st = c.GetStatus();
    if (!st.ok()) return Status(st.status().code(), "cart status: " + st.status().message());
    if (!rows && st->rows_total() > 0)
      rows = std::make_unique<ProgressReporter>(run_name + " rows", st->rows_total(), o.progress);
    if (rows) rows->Set(st->rows_done());
    if (st->run() == pb::RUN_STATE_DONE) {
      if (rows) rows->Finish();
      return *st;
    }
    if (st->run() != pb::RUN_STATE_STOPPED && st->run() != pb::RUN_STATE_PAUSED) continue;
    const bool paused = st->run() == pb::RUN_STATE_PAUSED;
    // No first fix is not a glitch a retry cures: the cart has not moved, the next try sees the
    // same frame. Stop with what the cart saw and needs.
    if (!paused && st->run_end_reason().rfind("no fiducial fix", 0) == 0) {
      if (rows) rows->Finish();
      return FailedPrecondition(
          "the cart got no first fix (" + st->run_end_reason() +
          "); plan fiducials for this camera (soi demo --fiducials plan, or soi plan-fiducials) "
          "or start the cart where two tags are in view");
    }
    Say(o.log, std::string("   the run ") + (paused ? "paused" : "stopped") + " (" +
                   (paused ? st->stop_reason() : st->run_end_reason()) +
                   "); recovering: re-arm, enable, resume");
    // Gives up only when recoveries stop making progress: a loaded machine may lose a Modbus
    // transaction every few rows, a broken setup loses them all.
    if (st->rows_done() > rows_at_recovery) recoveries = 0;
    rows_at_recovery = st->rows_done();
    if (++recoveries > 10)
      return Internal("the capture run did not complete: 10 recoveries without a new row");
    pb::Request rearm;
    rearm.mutable_rearm();
    pb::Request resume;
    if (paused) {
      resume.mutable_resume_run();
    } else {
      resume = start;
      resume.mutable_start_run()->set_resume(true);
    }
    // A step refused (the drive still reporting its fault a moment after the re-arm, say) is
    // tried again on the next round; only rounds without progress count against the run.
    for (const auto& [req, what] :
         {std::pair{rearm, "re-arm"}, std::pair{enable, "enable"}, std::pair{resume, "resume"}}) {
      Result<pb::Reply> r = c.Call(req);
      if (!r.ok() && std::string(what) != "re-arm") {
        Say(o.log,
            std::string("   ") + what + " refused: " + r.status().message() + "; trying again");
        std::this_thread::sleep_for(std::chrono::seconds(1));
        break;
      }
    }
  }
}

// `camera_model`: the intrinsics the cart uses, off by `model_sigma_px` (1 sigma).
std::string CartConfig(const DemoRunOptions& o, const fs::path& scene_file, const fs::path& out,
                       const fs::path& run_dir, double spacing, const fs::path& camera_model,
                       double model_sigma_px) {
  std::ostringstream y;
  y << "# soi-cartd for the demo: every device is the simulator's.\n"
    << "format_version: 1\nname: demo-cart\n"
    << "scene: " << scene_file.string() << "\n"
    << "fiducials: {map: " << (out / "fiducial-survey.yaml").string() << "}\n"
    << "data_dir: " << (out / "runs").string() << "\n"
    << "clock: " << (o.real_time ? "sim" : "lockstep") << "\n"
    << "sim: {socket: " << (run_dir / "sim.sock").string() << "}\n"
    << "drive: {type: zlac8015d, transport: rtu, device: " << (run_dir / "drive").string()
    << ", baud: 115200, slave_id: 1, watchdog_ms: 500, response_timeout_ms: 250}\n"
    << "gpio: {type: sim, socket: " << (run_dir / "sim.sock").string() << "}\n"
    << "camera: {type: sim, pixel_format: rgb24, model: " << camera_model.string()
    << ", model_sigma_px: " << model_sigma_px << "}\n"
    << "api: {socket: " << (run_dir / "cartd.sock").string() << "}\n"
    << "capture: {jpeg_quality: 90, encoder_threads: 1, disk_reserve_mb: 256, free_space: sim}\n"
    << "safety: {run_requires_console_link: false}\n"
    // Faster than the paper's 7 in/s cart so the demo fits in minutes: 10 frames/s at 0.5 m/s
    // is still an image every 5 cm along a row.
    << "zigzag: {row_spacing_m: " << spacing
    << ", speed_m_s: 0.5, transit_speed_m_s: 0.4, turn_rate_deg_s: 60, accel_m_s2: 0.4}\n"
    // The survey's sigma in the bearings' noise: its near tags are not gated away.
    << "tracking: {map_sigma_m: 0.01}\n"
    << "preview: {hz: 5}\n"
    << "console: {port: " << o.console_port << ", token_file: " << (out / "console-token").string()
    << "}\n";
  return y.str();
}

// How long a run took on the simulator's clock against the wall's, into `figure`, and a phrase
// for the stage's line: lockstep runs as fast as the machine allows, a real cart in real time.
std::string RunPace(const dataset::DatasetReader& run, double wall_s, bool real_time,
                    nlohmann::json* figure) {
  if (run.frame_count() < 2 || wall_s <= 0) return "no frames to time";
  const double sim_s = static_cast<double>(run.record(run.frame_count() - 1).capture_time_ns -
                                           run.record(0).capture_time_ns) *
                       1e-9;
  (*figure)["simulated_s"] = sim_s;
  (*figure)["wall_s"] = wall_s;
  (*figure)["times_real_time"] = sim_s / wall_s;
  char line[200];
  std::snprintf(line, sizeof(line), "%.0f s of capture in %.0f s (%.2f x real time, %s)", sim_s,
                wall_s, sim_s / wall_s,
                real_time ? "in real time" : "in lockstep; a real cart captures in real time");
  return line;
}

// The dense areas and the rest side by side (issue of density: the paper's seas are dense):
// each part's images and compression ratio (soi sea info --areas), its novel views' mean PSNR in
// the map's frame and its walkthrough frames' Table 3 measure (the mean distance to the images
// a frame was made from over the same for the nearest images). Frames count where they stand.
nlohmann::json ByDensity(const std::vector<scene::DenseCaptureArea>& dense, double spacing,
                         const nlohmann::json& bytes, const nlohmann::json& views,
                         const nlohmann::json& walk) {
  const std::size_t parts = dense.size() + 1;  // the last: elsewhere
  auto part_of = [&](const nlohmann::json& f) {
    return scene::DenseCaptureAreaAt(dense, {f.value("x", 0.0), f.value("y", 0.0)});
  };
  std::vector<double> psnr(parts, 0), trio(parts, 0), trio_all(parts, 0);
  std::vector<int> n_views(parts, 0), n_walk(parts, 0);
  for (const nlohmann::json& f : views) {
    if (!f.value("rendered", false) || f.value("outside_hull", false) || !f.contains("psnr_db"))
      continue;
    const std::size_t k = part_of(f);
    psnr[k] += f["psnr_db"].get<double>();
    ++n_views[k];
  }
  for (const nlohmann::json& f : walk) {
    if (!f.contains("trio_distance_m") || !f.contains("trio_distance_all_m")) continue;
    const std::size_t k = part_of(f);
    trio[k] += f["trio_distance_m"].get<double>();
    trio_all[k] += f["trio_distance_all_m"].get<double>();
    ++n_walk[k];
  }
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t k = 0; k < parts; ++k) {
    const nlohmann::json& b = k < dense.size() ? bytes["areas"][k] : bytes["elsewhere"];
    nlohmann::json p = {{"name", k < dense.size() ? dense[k].name : "elsewhere"},
                        {"row_spacing_m", k < dense.size() ? dense[k].row_spacing : spacing},
                        {"images", b.value("images", 0)},
                        {"compression_ratio", b.value("ratio", 0.0)},
                        {"novel_views", n_views[k]},
                        {"walkthrough_frames", n_walk[k]}};
    if (n_views[k] > 0) p["novel_view_psnr_db"] = psnr[k] / n_views[k];
    if (trio_all[k] > 0) p["trio_distance_ratio"] = trio[k] / trio_all[k];
    out.push_back(std::move(p));
  }
  return out;
}

// A `soi render --truth` summary's mean PSNR in the world's frame: the map-frame figure's
// companion, or the only figure when the render was scored in the world's frame.
double WorldFramePsnr(const nlohmann::json& summary) {
  return summary.value("mean_psnr_db_world_frame", summary.value("mean_psnr_db", 0.0));
}

// A figure for a table cell: numbers to 4 significant digits, strings without their quotes.
std::string Cell(const nlohmann::json& v) {
  if (v.is_number_float()) {
    char b[32];
    std::snprintf(b, sizeof(b), "%.4g", v.get<double>());
    return b;
  }
  return v.is_string() ? v.get<std::string>() : v.dump();
}

std::string Paragraph(const std::string& text) {
  return "<p>" + report::HtmlEscape(text) + "</p>\n";
}

std::string Section(const std::string& heading) {
  return "<h2>" + report::HtmlEscape(heading) + "</h2>\n";
}

std::string List(const std::vector<scene::StageDecision>& items, const std::string& id = "") {
  std::string html = id.empty() ? "<ul>\n" : "<ul id=\"" + id + "\">\n";
  for (const scene::StageDecision& s : items)
    html += "<li>" + report::HtmlEscape(s.ToString()) + "</li>\n";
  return html + "</ul>\n";
}

// OUT/report.html: every figure the demo produced, by stage, with relative links so the folder
// can be moved or served as it is.
// `soi render --truth` scores in the map's frame: where the bundle put the map in the world
// (its datum), when the bundle stage measured it.
void AddTruthFrame(const nlohmann::json& figures, std::vector<std::string>* args) {
  if (!figures.contains("bundle_pose") || !figures["bundle_pose"].contains("map_to_truth")) return;
  const nlohmann::json& m = figures["bundle_pose"]["map_to_truth"];
  char frame[96];
  std::snprintf(frame, sizeof(frame), "%.6f,%.6f,%.6f", m.value("x_m", 0.0), m.value("y_m", 0.0),
                m.value("yaw_deg", 0.0));
  args->insert(args->end(), {"--truth-frame", frame});
}

Status WriteReport(const std::vector<DemoStage>& times, const fs::path& out,
                   const std::string& title, const scene::StagePlan& plan,
                   const nlohmann::json& figures) {
  std::string html;
  // First what ran, how long it took and its headline figure; the sections follow.
  html += Section("Stage times");
  std::vector<std::vector<std::string>> stage_rows;
  double total = 0;
  for (const DemoStage& t : times) {
    stage_rows.push_back({t.name, std::to_string(std::lround(t.seconds)) + " s", t.result});
    total += t.seconds;
  }
  stage_rows.push_back({"total", std::to_string(std::lround(total)) + " s", ""});
  html += report::HtmlTable({"stage", "time", "result"}, stage_rows, "stages");

  auto img = [&](const std::string& rel, const std::string& alt) {
    if (fs::exists(out / rel)) html += report::ImageFigure(rel, alt, alt);
  };
  auto link = [&](const std::string& rel, const std::string& text) {
    if (fs::exists(out / rel)) html += "<p>" + report::HtmlLink(rel, text) + "</p>\n";
  };
  // A stage's summary as a two-column table of its numbers and words.
  auto table = [&](const nlohmann::json& j) {
    std::vector<std::vector<std::string>> rows;
    for (const auto& [k, v] : j.items())
      if (v.is_primitive()) rows.push_back({k, Cell(v)});
    html += report::HtmlTable({"figure", "value"}, rows);
  };
  std::ostringstream p;
  if (figures.contains("fiducials")) {
    const nlohmann::json& f = figures["fiducials"];
    html += Section("Fiducials");
    html += Paragraph(
        "The scene's own tags checked for the cart's camera (the mirror's nominal spec) with the "
        "planner's visibility: the tracker's measured limit of " +
        Cell(f.contains("check") ? f["check"].value("min_footprint_px", 0.0) : 0.0) +
        " px, the walls, the range. " +
        std::string(f.value("planned", false)
                        ? "They were " + f.value("why", std::string()) +
                              ", so `soi plan-fiducials` placed new ones, and the building "
                              "(the simulator) and its survey have those."
                        : "They were kept: " + f.value("why", std::string()) + "."));
    if (f.contains("check")) table(f["check"]);
    if (f.contains("plan")) table(f["plan"]);
  }
  if (figures.contains("intrinsics")) {
    html += Section("Camera calibration");
    html += Paragraph(
        "The cart started from the mirror's nominal spec; a calibration run fitted each model "
        "with the poses and the surveyed tags. The difference to the simulator's true camera "
        "scores the fit (it never enters it).");
    std::vector<std::vector<std::string>> rows;
    for (const auto& [model, f] : figures["intrinsics"]["fits"].items()) {
      rows.push_back(
          {model == figures["intrinsics"].value("chosen", "") ? model + " (chosen)" : model,
           Cell(f.value("rms_px", 0.0)), Cell(f.value("against_truth_rms_px", 0.0))});
    }
    rows.push_back({"nominal spec", "",
                    Cell(figures["intrinsics"]["against_truth"].value("start_rms_px", 0.0))});
    html += report::HtmlTable({"model", "reprojection RMS (px)", "from the true camera (px RMS)"},
                              rows, "intrinsics");
    link("intrinsics/intrinsics.html", "the calibration's report");
  }
  html += Section("Capture");
  if (figures.contains("capture")) {
    const auto& c = figures["capture"];
    p << c.value("frames", 0) << " frames over " << c.value("rows", 0) << " rows, row spacing "
      << c.value("spacing_m", 0.0) << " m.";
    html += Paragraph(p.str());
  }
  img("runs/capture/coverage.png", "coverage map: where images were captured");
  html += Section("Live pose against truth");
  if (figures.contains("live_pose")) {
    const auto& lp = figures["live_pose"];
    p.str("");
    p << "position RMS " << Cell(lp.value("position_rms_m", 0.0) * 1e3) << " mm, heading RMS "
      << Cell(lp.value("heading_rms_deg", 0.0)) << " deg over " << lp.value("frames", 0)
      << " frames.";
    html += Paragraph(p.str());
  }
  img("pose-error.svg", "live pose error along the run");
  if (figures.contains("bundle")) {
    html += Section("Bundle adjustment");
    if (figures.contains("bundle_pose")) {
      const auto& bp = figures["bundle_pose"];
      p.str("");
      p << "Bundle-adjusted pose against truth: position RMS "
        << Cell(bp.value("position_rms_m", 0.0) * 1e3) << " mm, heading RMS "
        << Cell(bp.value("heading_rms_deg", 0.0)) << " deg over " << bp.value("frames", 0)
        << " frames.";
      html += Paragraph(p.str());
    }
    img("bundle-pose-error.svg", "bundle-adjusted pose error against truth along the run");
    link("calibration/bundle.html",
         "the bundle adjustment's report (residuals, cost against time)");
    table(figures["bundle"]);
  }
  if (figures.contains("error_model")) {
    html += Section("Error model");
    html += Paragraph(
        "Each image's pose error bound on the bundle's poses: the paper's feasible region under "
        "hard bounds on every detection and fiducial, and the bundle's pose covariance "
        "(corner residuals and the fiducials' joint uncertainty propagated through the solve) "
        "at 99.9 % of a 2-D Gaussian. The truth only scores them.");
    for (const char* method : {"covariance", "region"}) {
      const std::string dir = std::string("error-model-") + method;
      img(dir + "/error_model.svg",
          std::string("error-bound map (") + method + "): the path coloured by each image's bound");
      link(dir + "/error_model.html", std::string("the error model's report (") + method + ")");
      if (figures["error_model"].contains(method)) table(figures["error_model"][method]);
    }
  }
  if (figures.contains("compression")) {
    html += Section("Compression");
    table(figures["compression"]);
  }
  if (figures.contains("novel_views")) {
    html += Section("Novel views beside the true images");
    html += Paragraph(
        "Reconstructed from the container through the prefetcher's cut (left) and the "
        "simulator's true image at the same viewpoint (right), along the scene's walk path.");
    table(figures["novel_views"]["summary"]);
    std::vector<std::vector<std::string>> rows;
    for (const auto& fr : figures["novel_views"]["frames"]) {
      if (!fr.contains("truth")) continue;
      std::ostringstream at;
      at << "(" << fr.value("x", 0.0) << ", " << fr.value("y", 0.0) << ")";
      const std::string file = "novel-views/" + fr.value("file", "");
      const std::string truth = "novel-views/" + fr.value("truth", "");
      rows.push_back({report::HtmlEscape(at.str()),
                      "<img src=\"" + report::HtmlEscape(file) + "\" width=\"256\">",
                      "<img src=\"" + report::HtmlEscape(truth) + "\" width=\"256\">",
                      report::HtmlEscape(Cell(fr["psnr_db"])) + " dB"});
    }
    html +=
        report::HtmlMarkupTable({"viewpoint", "reconstruction", "truth", "PSNR"}, rows, "novel");
  }
  if (figures.contains("oracle_true_poses") && figures.contains("compression") &&
      figures.contains("novel_views")) {
    html += Section("What pose error costs (oracle ablation)");
    html += Paragraph(
        "The figures above are on the bundle's poses, as a real cart's host would have them. "
        "Beside them the same stages from the simulator's true poses, an oracle no real cart "
        "has.");
    const nlohmann::json& a = figures["oracle_true_poses"];
    const nlohmann::json& c = figures["compression"];
    const nlohmann::json& v = figures["novel_views"]["summary"];
    html += report::HtmlTable(
        {"figure", "bundle poses", "true poses (oracle)"},
        {{"compression ratio", Cell(c.value("ratio", 0.0)),
          Cell(a.value("compression_ratio", 0.0))},
         {"compression mean PSNR (dB)", Cell(c.value("mean_psnr", 0.0)),
          Cell(a.value("compression_mean_psnr_db", 0.0))},
         {"novel views mean PSNR (dB), in the map's frame", Cell(v.value("mean_psnr_db", 0.0)),
          Cell(a.value("novel_view_mean_psnr_db", 0.0))},
         {"novel views mean PSNR (dB), in the world's frame (the map's "
          "datum counted)",
          Cell(WorldFramePsnr(v)), Cell(a.value("novel_view_mean_psnr_db", 0.0))},
         {"novel views mean SSIM", Cell(v.value("mean_ssim", 0.0)),
          Cell(a.value("novel_view_mean_ssim", 0.0))}},
        "oracle");
  }
  if (figures.contains("feature_warp")) {
    html += Section("Feature warp (the paper's Figure 7)");
    html += Paragraph(
        "Novel views from the captured images on the bundle's poses: blending without warping, "
        "the proxy warp, and the feature warp through the globalized features (soi features), "
        "beside the simulator's true image. The feature warp takes the proxy's field where the "
        "features confirm the proxy and the features' where they contradict it "
        "(docs/features.md).");
    const nlohmann::json& fw = figures["feature_warp"];
    std::vector<std::vector<std::string>> rows;
    for (const char* method : {"blend", "proxy", "feature"}) {
      rows.push_back({method, Cell(fw[method].value("mean_psnr_db", 0.0)),
                      Cell(fw[method].value("mean_ssim", 0.0)),
                      Cell(fw[method].value("mean_render_ms", 0.0))});
    }
    html += report::HtmlTable({"method", "mean PSNR (dB)", "mean SSIM", "render (ms)"}, rows);
    html += "<p>";
    // One view, side by side: blend, proxy, feature, truth.
    for (const char* file :
         {"figure7-blend/frame_00001.png", "figure7-proxy/frame_00001.png",
          "figure7-feature/frame_00001.png", "figure7-feature/truth_00001.png"}) {
      if (fs::exists(out / file)) {
        html += "<img src=\"" + std::string(file) + "\" width=\"24%\" alt=\"" + file + "\">";
      }
    }
    html += "</p>\n";
  }
  if (figures.contains("close_ups")) {
    html += Section("Object close-ups (VDGM + VDTM)");
    html += Paragraph(
        "Each close-up object of the scene filmed by 24 pinhole cameras, its true mesh degraded "
        "into a rough model, GrabCut masks seeded by it; the AR images of eight user cameras "
        "against the ideal AR image (PSNR and SSIM over the object's region, boundary errors "
        "along its true silhouette). The poses are the simulator's: an oracle (docs/vdgm.md).");
    std::vector<std::vector<std::string>> rows;
    for (const auto& [name, sm] : figures["close_ups"].items()) {
      for (const char* method : {"model", "vdtm", "vdgm"}) {
        const nlohmann::json& m = sm.value(method, nlohmann::json::object());
        rows.push_back(
            {name, method, Cell(m.value("mean_psnr_db", 0.0)), Cell(m.value("mean_ssim", 0.0)),
             std::to_string(m.value("boundary_errors", 0)), Cell(m.value("mean_ms", 0.0))});
      }
      link("close-ups/" + name + "/render/index.html", name + ": every user camera, side by side");
    }
    html += report::HtmlTable(
        {"object", "method", "mean PSNR (dB)", "mean SSIM", "boundary errors", "ms per frame"},
        rows);
  }
  if (figures.contains("walkthrough")) {
    html += Section("Walkthrough");
    if (fs::exists(out / "walkthrough.webm"))
      html += "<video src=\"walkthrough.webm\" controls width=\"640\"></video>\n";
    link("walkthrough/index.html", "every frame of the walkthrough");
    if (figures["walkthrough"].contains("prefetch")) {
      html += Section("Prefetching");
      html += Paragraph(
          "The walkthrough walked in real time through the prefetcher's cut (a memory budget, a "
          "bandwidth-limited reader over the container). The paper's Table 3 measure: the mean "
          "distance from the viewer to the images each frame was made from, over the same for "
          "the nearest captured images (1.00: always the best images).");
      table(figures["walkthrough"]["prefetch"]);
    }
  }
  if (figures.contains("by_density")) {
    html += Section("The paper's density against the sparse part");
    html += Paragraph(
        "The dense areas were captured again after the rest, rows a few centimetres apart (the "
        "paper's seas are dense: 1.5 inches between images on average); the rest of the building "
        "at the run's own spacing. Each part's images and compression ratio against raw RGB (the "
        "blobs of the viewpoints standing in it), the mean PSNR of the novel views in it (the "
        "map's frame) and the Table 3 measure of the walkthrough frames in it.");
    std::vector<std::vector<std::string>> rows;
    for (const nlohmann::json& part : figures["by_density"]) {
      auto num = [&](const char* key, int digits, const char* unit) {
        if (!part.contains(key)) return std::string("-");
        char b[32];
        std::snprintf(b, sizeof(b), "%.*f%s", digits, part[key].get<double>(), unit);
        return std::string(b);
      };
      rows.push_back({part.value("name", ""), num("row_spacing_m", 2, " m"),
                      std::to_string(part.value("images", 0)), num("compression_ratio", 1, ":1"),
                      num("novel_view_psnr_db", 2, " dB") + " (" +
                          std::to_string(part.value("novel_views", 0)) + " views)",
                      num("trio_distance_ratio", 2, "") + " (" +
                          std::to_string(part.value("walkthrough_frames", 0)) + " frames)"});
    }
    html += report::HtmlTable(
        {"part", "rows", "images", "compression", "novel views", "Table 3 measure"}, rows);
  }
  if (figures.contains("spacetime")) {
    const nlohmann::json& sp = figures["spacetime"];
    html += Section("Spacetime tetrahedra (a dynamic scene)");
    html += Paragraph(
        "The scene filmed by a rig of unsynchronised video cameras with audio (soi-sim "
        "multi-video); the time offsets measured from the clap, the navigation space, the "
        "correspondence fields and the colour correction (soi spacetime), and novel (view, time) "
        "points against the simulator's true images, beside the nearest frame and a plain "
        "cross-fade (docs/spacetime.md).");
    const nlohmann::json sc = sp.value("score", nlohmann::json::object());
    const nlohmann::json db = sc.value("mean_db", nlohmann::json::object());
    html += report::HtmlTable(
        {"figure", "value"},
        {{"time offsets, RMS error (ms)", Cell(1e3 * sc.value("offset_rms_s", 0.0))},
         {"colour correction, error (levels; uncorrected)",
          Cell(sc.value("colour_error_levels", 0.0)) + " (" +
              Cell(sc.value("colour_uncorrected_levels", 0.0)) + ")"},
         {"spacetime tetrahedra, mean PSNR (dB)", Cell(db.value("spacetime", 0.0))},
         {"nearest frame, mean PSNR (dB)", Cell(db.value("nearest", 0.0))},
         {"cross-fade, mean PSNR (dB)", Cell(db.value("cross_fade", 0.0))},
         {"trajectory render (ms a frame)",
          Cell(sp.value("trajectory", nlohmann::json::object()).value("ms_per_frame", 0.0))}});
    html += "<p>";
    for (const auto& probe : sc.value("probes", nlohmann::json::array())) {
      const std::string file = "spacetime/probes/" + probe.value("image", "");
      html += "<img src=\"" + report::HtmlEscape(file) +
              "\" alt=\"truth | spacetime | nearest | "
              "cross-fade\">";
    }
    html +=
        "</p>\n<p><a href=\"spacetime/index.html\">every figure</a>, <a "
        "href=\"spacetime/spacetime.mp4\">the trajectory video</a></p>\n";
  }
  html += Section("Stages the scene does not need");
  html += List(plan.Skipped());
  if (const auto missing = plan.NotImplemented(); !missing.empty()) {
    html += Section("Stages the scene needs that are not implemented");
    html += List(missing, "not-implemented");
  }
  return report::WriteTextFile(
      out / "report.html",
      report::HtmlPage(title, html,
                       "body{max-width:1100px;margin:2em auto;color:#222}td,th{padding:4px 8px;"
                       "text-align:left}img{max-width:100%;border:1px solid #ddd}"
                       "h2{margin-top:1.6em}"));
}

}  // namespace

Result<std::string> FindProgram(const std::string& name, const std::string& self,
                                const std::string& build_path) {
  const fs::path s = self;
  std::vector<fs::path> candidates{s.parent_path() / name,
                                   s.parent_path().parent_path().parent_path() / build_path};
  if (const char* path = std::getenv("PATH")) {
    std::stringstream dirs(path);
    for (std::string dir; std::getline(dirs, dir, ':');)
      if (!dir.empty()) candidates.push_back(fs::path(dir) / name);
  }
  std::string looked;
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec) && access(c.c_str(), X_OK) == 0) return c.string();
    looked += (looked.empty() ? "" : ", ") + c.string();
  }
  return NotFound("cannot find " + name + " (looked for " + looked + ")");
}

Status DemoRunOptions::Validate() const {
  if (soi_exe.empty()) return InvalidArgument("soi_exe: expected the soi program to run stages");
  if (!(spacing_m >= 0) || !std::isfinite(spacing_m))
    return InvalidArgument("spacing_m: " + std::to_string(spacing_m) +
                           " is not a row spacing in metres (0: the default)");
  if (console_port < 0 || console_port > 65535)
    return InvalidArgument("console_port: " + std::to_string(console_port) +
                           " is not in [0, 65535]");
  if (camera_size < 64 || camera_size > 2048)
    return InvalidArgument("camera_size: " + std::to_string(camera_size) +
                           " is not in [64, 2048] px");
  return Status::Ok();
}

Result<DemoRunSummary> RunDemo(const DemoRunOptions& o) {
  SOI_RETURN_IF_ERROR(o.Validate());
  // Quick: the small office (a capture of about two minutes) unless a scene is named.
  const std::string scene_name = o.scene.empty() ? (o.quick ? "office" : "gallery") : o.scene;
  Result<fs::path> found = scene::FindScene(scene_name);
  if (!found.ok()) return InvalidArgument("scene: " + found.status().message());
  if (!fs::exists(*found)) return InvalidArgument("scene: no scene file " + found->string());
  fs::path scene_file = fs::absolute(*found);
  Result<scene::Scene> scene = scene::LoadScene(scene_file);
  if (!scene.ok()) return Corrupt(scene.status().message());
  // Rows 1 m apart and an image every 5 cm along them: the density that fits the full demo in
  // about 15 minutes on 2 cores; a spacing of 0.5 m doubles the rows (and the capture time).
  const double spacing = o.spacing_m > 0 ? o.spacing_m : (o.quick ? 0.5 : 1.0);
  // The scene's dense areas (where walkthroughs go) at the paper's density, after the rest.
  const std::vector<scene::DenseCaptureArea> dense =
      o.dense ? scene->dense_capture : std::vector<scene::DenseCaptureArea>{};

  fs::path sim_exe = o.sim_exe, cartd_exe = o.cartd_exe;
  if (sim_exe.empty()) {
    auto p = FindProgram("soi-sim", o.soi_exe, (fs::path("hw_sim") / "soi-sim").string());
    if (!p.ok()) return NotFound("sim_exe: " + p.status().message());
    sim_exe = *p;
  }
  if (cartd_exe.empty()) {
    auto p =
        FindProgram("soi-cartd", o.soi_exe, (fs::path("cart") / "daemon" / "soi-cartd").string());
    if (!p.ok()) return NotFound("cartd_exe: " + p.status().message());
    cartd_exe = *p;
  }

  fs::path out = o.out;
  if (out.empty()) {
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(stamp, sizeof(stamp), "demo-%Y%m%d-%H%M%S", std::gmtime(&now));
    out = fs::path("out") / stamp;
  }
  std::error_code ec;
  fs::create_directories(out / "logs", ec);
  if (ec) return IoError("cannot create " + out.string() + ": " + ec.message());
  out = fs::canonical(out);
  Demo d(o, out, o.soi_exe, sim_exe, cartd_exe);

  // Unix socket paths must stay short: they live in a private folder under /tmp.
  char tmpl[] = "/tmp/soi-demo.XXXXXX";
  if (!mkdtemp(tmpl)) return IoError("cannot create a folder under /tmp");
  const fs::path run_dir = tmpl;
  struct RemoveDir {
    fs::path p;
    ~RemoveDir() {
      std::error_code e;
      fs::remove_all(p, e);
    }
  } remove_run_dir{run_dir};

  const scene::StagePlan plan = scene::PlanStages(scene->capabilities);
  // The close-ups run only for scenes that declare close-up objects (the plan says so).
  const bool close_ups = plan.Runs(scene::Stage::kObjectCloseUps);
  d.stage_count_ = (close_ups ? 15 : 14) + (dense.empty() ? 0 : 1);
  char intro[64];
  std::snprintf(intro, sizeof(intro), "%.2f", spacing);
  const bool dynamic = plan.Runs(scene::Stage::kSpacetimeTetrahedra);
  Say(o.print, "soi demo: scene " + scene->name +
                   (dynamic ? std::string(", dynamic (a video rig, spacetime tetrahedra)")
                            : ", rows every " + std::string(intro) + " m") +
                   ", output in " + out.string());
  for (const scene::StageDecision& s : plan.Skipped()) Say(o.print, "soi demo: " + s.ToString());
  for (const scene::StageDecision& s : plan.NotImplemented())
    Say(o.print, "soi demo: " + s.ToString());
  if (!dynamic) {
    if (!o.dense) {
      Say(o.print, "soi demo: dense capture: skipped, --no-dense");
    } else if (dense.empty()) {
      Say(o.print, "soi demo: dense capture: skipped, scene declares no dense_capture areas");
    } else {
      for (const scene::DenseCaptureArea& a : dense) {
        char line[160];
        std::snprintf(line, sizeof(line),
                      "soi demo: dense capture: '%s' again after the rest, rows every %.0f mm",
                      a.name.c_str(), a.row_spacing * 1e3);
        Say(o.print, line);
      }
    }
  }
  nlohmann::json figures;
  auto finish = [&]() -> Result<DemoRunSummary> {
    DemoRunSummary sum;
    sum.scene = scene->name;
    sum.out = out.string();
    sum.spacing_m = spacing;
    sum.stages = d.times_;
    for (const DemoStage& t : sum.stages) sum.total_s += t.seconds;
    sum.report_path = (out / "report.html").string();
    sum.figures_path = (out / "figures.json").string();
    if (fs::exists(out / "sea.soi")) sum.sea_path = (out / "sea.soi").string();
    if (fs::exists(out / "spacetime" / "spacetime.mp4"))
      sum.video_path = (out / "spacetime" / "spacetime.mp4").string();
    SOI_RETURN_IF_ERROR(
        WriteReport(sum.stages, out, "Sea of Images demo: " + scene->name, plan, figures));
    SOI_RETURN_IF_ERROR(report::WriteTextFile(sum.figures_path, figures.dump(2) + "\n"));
    return sum;
  };

  // A dynamic scene: filmed by a video rig and rendered by spacetime tetrahedra; the cart's
  // stages have nothing to do (the plan says so).
  if (dynamic) {
    d.stage_count_ = 2;
    const fs::path mv = out / "multi-video";
    if (Status stage = d.Stage(
            "multi-video capture (soi-sim multi-video: an arc of unsynchronised cameras with "
            "audio)",
            [&]() -> Result<std::string> {
              const std::vector<std::string> args = {"multi-video", scene_file.string(),
                                                     "--out",       mv.string(),
                                                     "--cameras",   "6",
                                                     "--duration",  o.quick ? "1.6" : "4",
                                                     "--size",      o.quick ? "320x192" : "480x288",
                                                     "--probes",    o.quick ? "6" : "12"};
              const Result<int> rc = RunToEnd(d.sim_exe_, args, out / "logs" / "multi-video.out",
                                              out / "logs" / "multi-video.log");
              if (!rc.ok() || *rc != 0)
                return Internal("soi-sim multi-video failed; see " +
                                (out / "logs" / "multi-video.log").string());
              return std::string("6 cameras, ") +
                     (o.quick ? "1.6 s at 320 x 192" : "4 s at 480 x 288");
            });
        !stage.ok())
      return stage;
    if (Status stage = d.Stage(
            "spacetime tetrahedra (soi spacetime: offsets from audio, navigation space, DIS "
            "fields, colour correction, probes against the simulator's truth, a trajectory video)",
            [&]() -> Result<std::string> {
              SOI_RETURN_IF_ERROR(d.RunSoi(
                  "spacetime", {"spacetime", mv.string(), "--out", (out / "spacetime").string()}));
              SOI_ASSIGN_OR_RETURN(figures["spacetime"],
                                   ReadJson(out / "spacetime" / "spacetime.json"));
              const nlohmann::json sc =
                  figures["spacetime"].value("score", nlohmann::json::object());
              const nlohmann::json db = sc.value("mean_db", nlohmann::json::object());
              return fmt::format(
                  "offsets {:.3f} ms RMS; probes: spacetime {:.2f} dB, nearest {:.2f} dB, "
                  "cross-fade {:.2f} dB",
                  1e3 * sc.value("offset_rms_s", 0.0), db.value("spacetime", 0.0),
                  db.value("nearest", 0.0), db.value("cross_fade", 0.0));
            });
        !stage.ok())
      return stage;
    return finish();
  }

  std::optional<DemoProcess> sim, cartd;
  // The mirror's nominal spec: what the cart assumes until its camera is calibrated. The
  // simulator's camera is a typical assembly of that mirror, a few pixels off it.
  const fs::path nominal_camera = out / "camera-nominal.yaml";
  if (Status s = report::WriteTextFile(
          nominal_camera,
          camera::CameraSpecToYaml(camera::NominalParaboloidSpec(o.camera_size, o.camera_size)));
      !s.ok())
    return s;
  // The scene's fiducials checked for the cart's camera; not enough of them for a capture, a
  // plan mounts new ones (the building gets them before the capture: the simulator renders the
  // planned scene, the survey measures it).
  if (Status stage = d.Stage(
          "fiducials for the cart's camera (soi plan-fiducials --check, a plan when they fall "
          "short)",
          [&]() -> Result<std::string> {
            nlohmann::json& f = figures["fiducials"];
            const std::vector<std::string> common = {"--camera", nominal_camera.string(),
                                                     "--target-bound", "0.05"};
            std::vector<std::string> check = {"plan-fiducials", scene_file.string(), "--out",
                                              (out / "fiducial-check").string(), "--check"};
            check.insert(check.end(), common.begin(), common.end());
            SOI_RETURN_IF_ERROR(d.RunSoi("fiducial-check", check));
            SOI_ASSIGN_OR_RETURN(f["check"], ReadJson(out / "fiducial-check" / "check.json"));
            const nlohmann::json& c = f["check"];
            const bool enough = c.value("enough", false);
            const std::string seen = fmt::format(
                "the scene's {} tags: of {} viewpoints {} see none, {} one, {} two or more at "
                ">= {:g} px",
                scene->fiducials.size(), c.value("viewpoints", 0), c.value("no_tag", 0),
                c.value("one_tag", 0), c.value("two_or_more", 0), c.value("min_footprint_px", 0.0));
            const bool replan = o.fiducials == DemoRunOptions::Fiducials::kPlan ||
                                (o.fiducials == DemoRunOptions::Fiducials::kAuto && !enough);
            f["planned"] = replan;
            if (!replan) {
              f["why"] = o.fiducials == DemoRunOptions::Fiducials::kScene && !enough
                             ? "kept as asked (--fiducials scene), though not enough"
                             : "enough for a capture";
              return seen + "; kept (" + f["why"].get<std::string>() + ")";
            }
            std::vector<std::string> args = {"plan-fiducials", scene_file.string(), "--out",
                                             (out / "fiducial-plan").string()};
            args.insert(args.end(), common.begin(), common.end());
            SOI_RETURN_IF_ERROR(d.RunSoi("fiducial-plan", args));
            SOI_ASSIGN_OR_RETURN(const nlohmann::json p,
                                 ReadJson(out / "fiducial-plan" / "plan.json"));
            f["plan"] = p.value("planned", nlohmann::json::object());
            f["why"] = enough ? "a plan asked for (--fiducials plan)" : "not enough for a capture";
            scene_file = out / "fiducial-plan" / (scene_file.stem().string() + "-planned.yaml");
            Result<scene::Scene> planned = scene::LoadScene(scene_file);
            if (!planned.ok()) return planned.status();
            *scene = std::move(*planned);
            return seen + "; " + f["why"].get<std::string>() + ": planned " +
                   std::to_string(scene->fiducials.size()) + " fiducials (" +
                   scene_file.filename().string() + ")";
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "simulator (soi-sim: drive on a Modbus RTU pty, GPIO, ray-traced camera)",
          [&]() -> Result<std::string> {
            // The building's fiducial map as a survey records it (1 cm, 1 degree, one tag in twenty
            // misread): the only map the cart and the bundle see. What it got wrong stays in the
            // log.
            const Result<int> surveyed = RunToEnd(
                d.sim_exe_,
                {"survey", scene_file.string(), "-o", (out / "fiducial-survey.yaml").string()},
                out / "logs" / "soi-sim-survey.out", out / "logs" / "soi-sim-survey.log");
            if (!surveyed.ok() || *surveyed != 0)
              return Internal("soi-sim survey failed; see " +
                              (out / "logs" / "soi-sim-survey.log").string());
            std::vector<std::string> args = {
                "--scene",
                scene_file.string(),
                "--modbus-pty",
                (run_dir / "drive").string(),
                "--control",
                (run_dir / "sim.sock").string(),
                "--camera-size",
                std::to_string(o.camera_size) + "x" + std::to_string(o.camera_size),
                "--camera-rate",
                "10",
                "--truth-log",
                (out / "truth.csv").string(),
                "--camera-truth",
                (out / "truth-camera.yaml").string(),
                "--log-level",
                "warn"};
            // The cart moves a lockstep simulator's time itself (clock: lockstep).
            if (!o.real_time) args.push_back("--lockstep");
            Result<DemoProcess> p = DemoProcess::Start(
                d.sim_exe_, args, out / "logs" / "soi-sim.out", out / "logs" / "soi-sim.log");
            if (!p.ok()) return p.status();
            sim = std::move(*p);
            const Status ready = sim->WaitForLine("soi-sim: ready", std::chrono::seconds(60));
            if (!ready.ok()) return Status(ready.code(), "soi-sim: " + ready.message());
            figures["clock"] = o.real_time ? "real time" : "lockstep";
            return std::string("ready, ") + std::to_string(o.camera_size) +
                   " px colour camera at 10 Hz, " +
                   (o.real_time ? "in real time" : "in lockstep with the cart") +
                   "; fiducials surveyed into fiducial-survey.yaml";
          });
      !stage.ok())
    return stage;

  // soi-cartd with `config` (its text) written to OUT/NAME.yaml; ready when this returns.
  const auto start_cartd = [&](const std::string& name,
                               const std::string& config) -> Result<DemoProcess> {
    SOI_RETURN_IF_ERROR(report::WriteTextFile(out / (name + ".yaml"), config));
    Result<DemoProcess> p =
        DemoProcess::Start(d.cartd_exe_, {"--config", (out / (name + ".yaml")).string()},
                           out / "logs" / (name + ".out"), out / "logs" / (name + ".log"));
    if (!p.ok()) return p.status();
    const Status ready = p->WaitForLine("soi-cartd: ready", std::chrono::seconds(60));
    if (!ready.ok()) return Status(ready.code(), "soi-cartd: " + ready.message());
    // The operator console's login URL (a fresh token for each output folder).
    std::istringstream log(ReadFile(p->stderr_path()));
    for (std::string line; std::getline(log, line);) {
      const std::size_t at = line.find("console: http");
      if (at != std::string::npos) {
        Say(o.print, "   operator console: " + line.substr(at + 9));
        break;
      }
    }
    return p;
  };

  // A real cart's camera is calibrated before it captures: a coarse zigzag with the mirror's
  // nominal spec, then `soi calibrate intrinsics` on it (the poses, the tags under the survey's
  // prior and the camera together). The simulator's true camera only scores the result.
  const fs::path intrinsics = out / "intrinsics";
  // A mirror's nominal spec is good to about 1 % of the image (docs/camera-models.md); the
  // calibration then to its reprojection RMS.
  const double kNominalSigmaPx = 0.015 * o.camera_size;
  double calibrated_sigma_px = 0.3;
  // Rows 1 m apart in the small office (a few rows), 2 m (the cart's widest) in the gallery.
  const double calibration_spacing = o.quick ? 1.0 : 2.0;
  if (Status stage = d.Stage(
          "calibration run (soi-cartd with the mirror's nominal intrinsics, rows every " +
              std::to_string(static_cast<int>(std::lround(calibration_spacing * 100))) +
              " cm) and soi calibrate intrinsics",
          [&]() -> Result<std::string> {
            double cal_wall_s = 0;
            SOI_ASSIGN_OR_RETURN(
                DemoProcess cal_cartd,
                start_cartd("cart-calibration",
                            CartConfig(o, scene_file, out, run_dir, calibration_spacing,
                                       nominal_camera, kNominalSigmaPx)));
            {
              auto c = cart::api::ApiClient::Connect((run_dir / "cartd.sock").string(), "soi-demo");
              if (!c.ok())
                return Status(c.status().code(), "cart daemon: " + c.status().ToString());
              // Rows kept 0.3 m further from the walls: on the nominal spec the live pose is
              // centimetres off, more where the tags are seen low (the gallery's).
              const auto t0 = Clock::now();
              // At 0.8 m/s: an image every 8 cm is plenty for the fit, and the run is shorter.
              SOI_RETURN_IF_ERROR(
                  CaptureRun(**c, "calibration", calibration_spacing, 0.3, o, {}, 0.8).status());
              cal_wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
            }
            cal_cartd.Stop();
            const fs::path cal_dataset = out / "runs" / "calibration" / "dataset";
            std::string pace;
            if (auto r = dataset::DatasetReader::Open(cal_dataset); r.ok())
              pace = RunPace(**r, cal_wall_s, o.real_time, &figures["calibration_run"]);
            SOI_RETURN_IF_ERROR(d.RunSoi(
                "calibrate-intrinsics",
                {"calibrate", "intrinsics", cal_dataset.string(), "--out", intrinsics.string(),
                 "--truth-camera", (out / "truth-camera.yaml").string()}));
            SOI_ASSIGN_OR_RETURN(const nlohmann::json j, ReadJson(intrinsics / "intrinsics.json"));
            const std::string chosen = j.value("chosen", std::string());
            if (chosen.empty()) return Internal("soi calibrate intrinsics: no fit converged");
            nlohmann::json fig = {{"chosen", chosen}};
            for (const nlohmann::json& f : j["fits"]) {
              fig["fits"][f.value("model", std::string())] = {
                  {"rms_px", f.value("rms_px", 0.0)},
                  {"against_truth_rms_px",
                   f.value("against_truth", nlohmann::json::object()).value("rms_px", 0.0)}};
              if (f.value("model", std::string()) == chosen) {
                fig["rms_px"] = f.value("rms_px", 0.0);
                fig["against_truth"] = f.value("against_truth", nlohmann::json::object());
              }
            }
            figures["intrinsics"] = fig;
            calibrated_sigma_px = std::max(0.3, fig.value("rms_px", 0.0));
            char line[240];
            std::snprintf(line, sizeof(line),
                          "%s: reprojection RMS %.3f px; %.2f px RMS from the true camera "
                          "(the nominal spec: %.2f px)",
                          chosen.c_str(), fig.value("rms_px", 0.0),
                          fig["against_truth"].value("rms_px", 0.0),
                          fig["against_truth"].value("start_rms_px", 0.0));
            return std::string(line) + (pace.empty() ? "" : "; the run: " + pace);
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "cart daemon (soi-cartd over Modbus RTU with the calibrated camera, tracking fiducials, "
          "capturing JPEG frames)",
          [&]() -> Result<std::string> {
            SOI_ASSIGN_OR_RETURN(
                cartd,
                start_cartd("cart", CartConfig(o, scene_file, out, run_dir, spacing,
                                               intrinsics / "camera.yaml", calibrated_sigma_px)));
            return std::string("ready");
          });
      !stage.ok())
    return stage;

  const fs::path dataset = out / "runs" / "capture" / "dataset";
  if (Status stage = d.Stage(
          "automated zigzag capture run",
          [&]() -> Result<std::string> {
            auto c = cart::api::ApiClient::Connect((run_dir / "cartd.sock").string(), "soi-demo");
            if (!c.ok()) return Status(c.status().code(), "cart daemon: " + c.status().ToString());
            const auto t0 = Clock::now();
            SOI_ASSIGN_OR_RETURN(const pb::Status st,
                                 CaptureRun(**c, "capture", spacing, 0, o, dense));
            const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
            c->reset();
            cartd->Stop();  // flushes and closes the dataset
            cartd.reset();
            // The frames the dataset holds (the daemon's counters restart with each resumed leg).
            auto reader = dataset::DatasetReader::Open(dataset);
            if (!reader.ok()) return Corrupt("the capture: " + reader.status().ToString());
            const std::size_t frames = (*reader)->frame_count();
            figures["capture"] = {{"frames", frames},
                                  {"rows", st.rows_total()},
                                  {"spacing_m", spacing},
                                  {"end", st.run_end_reason()}};
            return std::to_string(frames) + " frames over " + std::to_string(st.rows_total()) +
                   " rows; " + RunPace(**reader, wall_s, o.real_time, &figures["capture"]);
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "check the capture and compare the live pose with the truth",
          [&]() -> Result<std::string> {
            SOI_RETURN_IF_ERROR(d.RunSoi("dataset-check", {"dataset", "check", dataset.string()}));
            sim->Stop();  // the truth log is complete once the simulator has flushed it
            sim.reset();
            SOI_RETURN_IF_ERROR(d.RunSoi(
                "eval-poses",
                {"eval", "poses", dataset.string(), "--truth", (out / "truth.csv").string(),
                 "--svg", (out / "pose-error.svg").string(), "--json"}));
            SOI_ASSIGN_OR_RETURN(figures["live_pose"], ReadJson(out / "logs" / "eval-poses.out"));
            char line[160];
            std::snprintf(line, sizeof(line),
                          "dataset checks clean; live pose RMS %.1f mm, %.3f deg",
                          figures["live_pose"].value("position_rms_m", 0.0) * 1e3,
                          figures["live_pose"].value("heading_rms_deg", 0.0));
            return std::string(line);
          });
      !stage.ok())
    return stage;

  const fs::path calib = out / "calibration";
  if (Status stage = d.Stage(
          "offline tracking (soi track: every frame re-detected at full quality)",
          [&]() -> Result<std::string> {
            SOI_RETURN_IF_ERROR(d.RunSoi("track", {"track", dataset.string(), "--threads", "2"}));
            SOI_ASSIGN_OR_RETURN(const nlohmann::json offline,
                                 ReadJson(dataset / "detections-offline.json"));
            const nlohmann::json t = offline.value("summary", nlohmann::json());
            figures["tracking"] = t;
            char line[200];
            std::snprintf(line, sizeof(line),
                          "%d offline and %d live detections; corners agree to %.3f px RMS",
                          t.value("offline_detections", 0), t.value("live_detections", 0),
                          t.value("agreement", nlohmann::json::object()).value("rms_px", 0.0));
            return std::string(line);
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "bundle adjustment (soi bundle: poses and fiducials, Ceres)",
          [&]() -> Result<std::string> {
            // Every frame's marginal covariance: what the error model propagates.
            SOI_RETURN_IF_ERROR(
                d.RunSoi("bundle", {"bundle", dataset.string(), "--out", calib.string(),
                                    "--detections", "live-first", "--covariance-frames", "-1"}));
            SOI_ASSIGN_OR_RETURN(const nlohmann::json b, ReadJson(calib / "bundle.json"));
            figures["bundle"] = b.value("summary", nlohmann::json::object());
            SOI_RETURN_IF_ERROR(
                d.RunSoi("eval-bundle",
                         {"eval", "poses", dataset.string(), "--truth",
                          (out / "truth.csv").string(), "--poses", (calib / "bundle.json").string(),
                          "--svg", (out / "bundle-pose-error.svg").string(), "--json"}));
            SOI_ASSIGN_OR_RETURN(figures["bundle_pose"],
                                 ReadJson(out / "logs" / "eval-bundle.out"));
            char line[200];
            std::snprintf(line, sizeof(line),
                          "reprojection RMS %.3f px; pose RMS against truth %.1f mm, %.3f deg",
                          figures["bundle"].value("rms_px", 0.0),
                          figures["bundle_pose"].value("position_rms_m", 0.0) * 1e3,
                          figures["bundle_pose"].value("heading_rms_deg", 0.0));
            return std::string(line);
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "error model (soi error-model on the bundle's poses: the paper's region, and the "
          "bundle's covariance propagated)",
          [&]() -> Result<std::string> {
            // The paper's feasible region under hard bounds, and the bundle's own pose
            // covariance (corner residuals and the fiducials' joint uncertainty propagated
            // through the solve), each scored against the truth.
            for (const char* method : {"region", "covariance"}) {
              const fs::path em = out / (std::string("error-model-") + method);
              SOI_RETURN_IF_ERROR(d.RunSoi(std::string("error-model-") + method,
                                           {"error-model", dataset.string(), "--out", em.string(),
                                            "--poses", (calib / "bundle.json").string(), "--method",
                                            method, "--truth", (out / "truth.csv").string()}));
              SOI_ASSIGN_OR_RETURN(const nlohmann::json e, ReadJson(em / "error_model.json"));
              figures["error_model"][method] = e.value("summary", nlohmann::json::object());
            }
            const nlohmann::json& r = figures["error_model"]["region"];
            const nlohmann::json& c = figures["error_model"]["covariance"];
            char line[300];
            std::snprintf(
                line, sizeof(line),
                "covariance: median bound %.1f mm, true error within it in %.1f %% of frames, "
                "median bound/true %.2f; region: %.1f mm, %.1f %%, %.2f (%zu of %zu bounded)",
                c.value("bound_median_m", 0.0) * 1e3, c.value("true_error_within_bound", 0.0) * 100,
                c.value("bound_over_true_error_median", 0.0), r.value("bound_median_m", 0.0) * 1e3,
                r.value("true_error_within_bound", 0.0) * 100,
                r.value("bound_over_true_error_median", 0.0), r.value("bounded", std::size_t{0}),
                r.value("frames", std::size_t{0}));
            return std::string(line);
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "compression (soi compress: the multiresolution tree of reference and residual images)",
          [&]() -> Result<std::string> {
            SOI_RETURN_IF_ERROR(d.RunSoi(
                "compress",
                {"compress", dataset.string(), "-o", (out / "sea.soi").string(), "--poses",
                 (calib / "bundle.json").string(), "--json", (out / "compress.json").string()}));
            SOI_ASSIGN_OR_RETURN(figures["compression"], ReadJson(out / "compress.json"));
            const nlohmann::json& c = figures["compression"];
            char line[200];
            std::snprintf(line, sizeof(line),
                          "%.1f:1 against raw RGB at a mean PSNR of %.2f dB (%zu images, %.2f MB)",
                          c.value("ratio", 0.0), c.value("mean_psnr", 0.0),
                          c.value("images", std::size_t{0}),
                          static_cast<double>(c.value("file_bytes", std::size_t{0})) / 1e6);
            return std::string(line);
          });
      !stage.ok())
    return stage;

  if (Status stage =
          d.Stage("novel views against the simulator's true images (soi render --truth)",
                  [&]() -> Result<std::string> {
                    // Scored in the map's frame: a walker asks for views in the map, whose
                    // datum (where the survey's priors left it, a few mm) is a figure of its
                    // own (the bundle stage's); the world-frame score stays beside it.
                    std::vector<std::string> args = {
                        "render", (out / "sea.soi").string(),     "--path", scene_file.string(),
                        "--out",  (out / "novel-views").string(), "--size", "512x512",
                        "--step", o.quick ? "0.5" : "1.0",        "--truth"};
                    AddTruthFrame(figures, &args);
                    SOI_RETURN_IF_ERROR(d.RunSoi("render-truth", args));
                    SOI_ASSIGN_OR_RETURN(figures["novel_views"],
                                         ReadJson(out / "novel-views" / "frames.json"));
                    const nlohmann::json& sm = figures["novel_views"]["summary"];
                    char line[240];
                    std::snprintf(line, sizeof(line),
                                  "%d views, mean PSNR %.2f dB (in the map's frame; %.2f dB in "
                                  "the world's), SSIM %.3f against the truth",
                                  sm.value("truth_frames_scored", 0), sm.value("mean_psnr_db", 0.0),
                                  WorldFramePsnr(sm), sm.value("mean_ssim", 0.0));
                    return std::string(line);
                  });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "globalized features and the feature warp (soi features on the bundle's poses; "
          "blend, proxy and feature from the captured images: the paper's Figure 7)",
          [&]() -> Result<std::string> {
            // Thinned to a few hundred images: the globalization's time grows with the images
            // and the sources (docs/features.md has the error against run time).
            const fs::path feat = out / "features.feat";
            SOI_RETURN_IF_ERROR(
                d.RunSoi("features",
                         {"features", dataset.string(), "--poses", (calib / "bundle.json").string(),
                          "--out", feat.string(), "--max-images", o.quick ? "300" : "1200"}));
            nlohmann::json& fw = figures["feature_warp"];
            for (const char* method : {"blend", "proxy", "feature"}) {
              const fs::path dir = out / (std::string("figure7-") + method);
              std::vector<std::string> args = {
                  "render",     dataset.string(),    "--poses",  (calib / "bundle.json").string(),
                  "--features", feat.string(),       "--method", method,
                  "--path",     scene_file.string(), "--out",    dir.string(),
                  "--size",     "512x512",           "--step",   o.quick ? "1.0" : "3.0",
                  "--truth"};
              AddTruthFrame(figures, &args);
              SOI_RETURN_IF_ERROR(d.RunSoi(std::string("render-") + method, args));
              SOI_ASSIGN_OR_RETURN(const nlohmann::json v, ReadJson(dir / "frames.json"));
              fw[method] = v["summary"];
            }
            char line[240];
            std::snprintf(line, sizeof(line),
                          "mean PSNR blend %.2f dB, proxy %.2f dB, feature %.2f dB (%d views, "
                          "bundle poses, the map's frame)",
                          fw["blend"].value("mean_psnr_db", 0.0),
                          fw["proxy"].value("mean_psnr_db", 0.0),
                          fw["feature"].value("mean_psnr_db", 0.0),
                          fw["feature"].value("truth_frames_scored", 0));
            return std::string(line);
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "oracle ablation: the same container and views from the true poses (what pose error "
          "costs)",
          [&]() -> Result<std::string> {
            // True poses are an oracle no real cart has: only beside the figures above, to say
            // what the bundle's pose error costs in compression ratio and in dB.
            SOI_RETURN_IF_ERROR(
                d.RunSoi("compress-oracle",
                         {"compress", dataset.string(), "-o", (out / "sea-oracle.soi").string(),
                          "--truth-log", (out / "truth.csv").string(), "--json",
                          (out / "compress-oracle.json").string()}));
            SOI_RETURN_IF_ERROR(
                d.RunSoi("render-truth-oracle",
                         {"render", (out / "sea-oracle.soi").string(), "--path",
                          scene_file.string(), "--out", (out / "novel-views-oracle").string(),
                          "--size", "512x512", "--step", o.quick ? "0.5" : "1.0", "--truth"}));
            SOI_ASSIGN_OR_RETURN(const nlohmann::json c, ReadJson(out / "compress-oracle.json"));
            SOI_ASSIGN_OR_RETURN(const nlohmann::json v,
                                 ReadJson(out / "novel-views-oracle" / "frames.json"));
            const nlohmann::json& vs = v["summary"];
            nlohmann::json& a = figures["oracle_true_poses"];
            a["compression_ratio"] = c.value("ratio", 0.0);
            a["compression_mean_psnr_db"] = c.value("mean_psnr", 0.0);
            a["novel_view_mean_psnr_db"] = vs.value("mean_psnr_db", 0.0);
            a["novel_view_mean_ssim"] = vs.value("mean_ssim", 0.0);
            const nlohmann::json& bundle_views = figures["novel_views"]["summary"];
            const double dpsnr =
                bundle_views.value("mean_psnr_db", 0.0) - vs.value("mean_psnr_db", 0.0);
            a["novel_view_psnr_cost_db"] = -dpsnr;
            // And in the world's frame, the map's datum counted as error too.
            const double dpsnr_world = WorldFramePsnr(bundle_views) - vs.value("mean_psnr_db", 0.0);
            a["novel_view_psnr_cost_world_frame_db"] = -dpsnr_world;
            char line[280];
            std::snprintf(line, sizeof(line),
                          "true poses: %.1f:1 at %.2f dB, novel views %.2f dB (bundle poses: "
                          "%+.2f dB in the map's frame, %+.2f dB in the world's)",
                          c.value("ratio", 0.0), c.value("mean_psnr", 0.0),
                          vs.value("mean_psnr_db", 0.0), dpsnr, dpsnr_world);
            return std::string(line);
          });
      !stage.ok())
    return stage;

  if (Status stage = d.Stage(
          "walkthrough along the scene's path (soi render through the prefetcher, ffmpeg)",
          [&]() -> Result<std::string> {
            const fs::path walk = out / "walkthrough";
            // Walked at 1 m/s in real time with a 40 MB/s reader: the paper's Table 3 setting.
            const double step = o.quick ? 0.2 : 0.1, speed = 1.0;
            SOI_RETURN_IF_ERROR(d.RunSoi("render-walk", {"render",
                                                         (out / "sea.soi").string(),
                                                         "--path",
                                                         scene_file.string(),
                                                         "--out",
                                                         walk.string(),
                                                         "--view",
                                                         "planar",
                                                         "--size",
                                                         "640x480",
                                                         "--fov",
                                                         "90",
                                                         "--pitch",
                                                         "-25",
                                                         "--step",
                                                         std::to_string(step),
                                                         "--real-time",
                                                         "--speed",
                                                         std::to_string(speed),
                                                         "--reader-mb-s",
                                                         "40"}));
            SOI_ASSIGN_OR_RETURN(const nlohmann::json frames, ReadJson(walk / "frames.json"));
            figures["walkthrough"] = frames["summary"];
            // A video when ffmpeg is there (at the walk's own pace; VP9 in WebM, which browsers
            // play without H.264); the PNGs are the walkthrough either way.
            const Result<int> rc =
                RunToEnd("ffmpeg",
                         {"-y", "-loglevel", "error", "-framerate",
                          std::to_string(std::lround(speed / step)), "-i",
                          (walk / "frame_%05d.png").string(), "-c:v", "libvpx-vp9", "-deadline",
                          "realtime", "-cpu-used", "8", "-b:v", "2M", "-pix_fmt", "yuv420p",
                          (out / "walkthrough.webm").string()},
                         out / "logs" / "ffmpeg.out", out / "logs" / "ffmpeg.log");
            const bool video = rc.ok() && *rc == 0;
            const nlohmann::json& pf =
                figures["walkthrough"].value("prefetch", nlohmann::json::object());
            char line[200];
            std::snprintf(
                line, sizeof(line),
                "%d frames at %.1f m/s, trio distance ratio %.2f (Table 3), %d without images",
                figures["walkthrough"].value("frames", 0), speed,
                pf.value("trio_distance_ratio", 0.0), pf.value("frames_without_images", 0));
            return std::string(line) + (video ? ", walkthrough.webm"
                                              : " (no video: ffmpeg failed, see logs/ffmpeg.log)");
          });
      !stage.ok())
    return stage;

  if (!dense.empty()) {
    if (Status stage = d.Stage(
            "the paper's density against the sparse part (the dense areas' images, novel views "
            "and walkthrough frames beside the rest's)",
            [&]() -> Result<std::string> {
              SOI_RETURN_IF_ERROR(
                  d.RunSoi("sea-info-areas",
                           {"sea", "info", (out / "sea.soi").string(), "--areas",
                            scene_file.string(), "--json", (out / "sea-areas.json").string()}));
              SOI_ASSIGN_OR_RETURN(const nlohmann::json bytes, ReadJson(out / "sea-areas.json"));
              SOI_ASSIGN_OR_RETURN(const nlohmann::json walk,
                                   ReadJson(out / "walkthrough" / "frames.json"));
              figures["by_density"] =
                  ByDensity(dense, spacing, bytes, figures["novel_views"]["frames"],
                            walk.value("frames", nlohmann::json::array()));
              std::string line;
              for (const nlohmann::json& part : figures["by_density"]) {
                char b[240];
                std::snprintf(b, sizeof(b),
                              "%s%s (rows %.0f mm): %d images, %.1f:1, novel views %.2f dB (%d), "
                              "Table 3 %.2f (%d frames)",
                              line.empty() ? "" : "; ", part.value("name", "").c_str(),
                              part.value("row_spacing_m", 0.0) * 1e3, part.value("images", 0),
                              part.value("compression_ratio", 0.0),
                              part.value("novel_view_psnr_db", 0.0), part.value("novel_views", 0),
                              part.value("trio_distance_ratio", 0.0),
                              part.value("walkthrough_frames", 0));
                line += b;
              }
              return line;
            });
        !stage.ok())
      return stage;
  }

  if (close_ups) {
    if (Status stage = d.Stage(
            "object close-ups (soi-sim object-capture, soi close-up: model, VDTM, VDGM+VDTM "
            "against the simulator's truth; the simulator's poses, an oracle)",
            [&]() -> Result<std::string> {
              std::string line;
              for (const scene::Object& obj : scene->objects) {
                if (!obj.close_up) continue;
                const fs::path dir = out / "close-ups" / obj.name;
                const Result<int> rc =
                    RunToEnd(d.sim_exe_,
                             {"object-capture", scene_file.string(), "--object", obj.name, "--out",
                              dir.string()},
                             out / "logs" / ("object-capture-" + obj.name + ".out"),
                             out / "logs" / ("object-capture-" + obj.name + ".log"));
                if (!rc.ok() || *rc != 0) {
                  return Internal(
                      "soi-sim object-capture " + obj.name + " failed; see " +
                      (out / "logs" / ("object-capture-" + obj.name + ".log")).string());
                }
                SOI_RETURN_IF_ERROR(
                    d.RunSoi("close-up-" + obj.name,
                             {"close-up", dir.string(), "--out", (dir / "render").string()}));
                SOI_ASSIGN_OR_RETURN(const nlohmann::json f,
                                     ReadJson(dir / "render" / "frames.json"));
                figures["close_ups"][obj.name] = f["summary"];
                const nlohmann::json& sm = f["summary"];
                line += fmt::format(
                    "{}{}: model {:.2f} / VDTM {:.2f} / VDGM+VDTM {:.2f} dB",
                    line.empty() ? "" : "; ", obj.name, sm["model"].value("mean_psnr_db", 0.0),
                    sm["vdtm"].value("mean_psnr_db", 0.0), sm["vdgm"].value("mean_psnr_db", 0.0));
              }
              return line;
            });
        !stage.ok())
      return stage;
  }

  return finish();
}

}  // namespace soi::demo
