// `soi demo [--scene NAME] [--quick] [--spacing M] [--out DIR]`: the main job on a simulated
// scene, end to end. soi-sim serves the scene's devices (the ZLAC8015D drive over Modbus RTU on a
// pty, GPIO, the ray-traced catadioptric camera), soi-cartd drives an automated zigzag capture
// run against it, and then each host stage runs as a `soi` subcommand of its own (so a stage of
// the demo is exactly what a user would type), timed, its figures gathered into DIR/report.html.
//
// The scene's declared capabilities decide which stages run (scene/stages.hpp); the report says
// what was skipped and why.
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
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "demo_process.hpp"
#include "soi/cart/api/api_client.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/scene/find.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/common/scene/stages.hpp"
#include "soi/host/calibration/report.hpp"

namespace soi::cli {
namespace {

namespace fs = std::filesystem;
namespace pb = ::soi::v1::cart;
using SteadyClock = std::chrono::steady_clock;

constexpr const char* kCommand = "demo";  // Fail's prefix: "soi demo: ..."

struct DemoOptions {
  std::string scene;  // empty: gallery, or office with --quick
  bool quick = false;
  double spacing = 0;  // 0: 1 m, or 0.5 m with --quick (the small office)
  std::string out;
  std::string sim_exe, cartd_exe;  // default: FindProgram's search
  int console_port = 0;            // 0: any free port
  int camera_size = 512;
};

// The program `name` the demo runs, found relative to this one: next to it (installed, all
// programs share one bin/), then where the build tree puts it (`build_path`, relative to the build
// directory, which is two levels above host/cli/soi), then on PATH. Fails naming every place.
fs::path FindProgram(const std::string& name, const fs::path& self, const fs::path& build_path) {
  std::vector<fs::path> candidates{self.parent_path() / name,
                                   self.parent_path().parent_path().parent_path() / build_path};
  if (const char* path = std::getenv("PATH")) {
    std::stringstream dirs(path);
    for (std::string dir; std::getline(dirs, dir, ':');)
      if (!dir.empty()) candidates.push_back(fs::path(dir) / name);
  }
  std::string looked;
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec) && access(c.c_str(), X_OK) == 0) return c;
    looked += (looked.empty() ? "" : ", ") + c.string();
  }
  Fail(kCommand, kExitCannotOpen,
       "cannot find " + name + " (looked for " + looked + "); name it with --" +
           (name == "soi-sim" ? "sim" : "cartd"));
}

struct StageTime {
  std::string name;
  double seconds = 0;
  std::string result;  // one line for the report
};

// The demo's own state: where things are, what ran, how long it took.
class Demo {
 public:
  Demo(DemoOptions o, fs::path out, fs::path self) : o_(std::move(o)), out_(std::move(out)) {
    soi_ = self;
    sim_exe_ = o_.sim_exe.empty() ? FindProgram("soi-sim", self, fs::path("hw_sim") / "soi-sim")
                                  : fs::path(o_.sim_exe);
    cartd_exe_ = o_.cartd_exe.empty()
                     ? FindProgram("soi-cartd", self, fs::path("cart") / "daemon" / "soi-cartd")
                     : fs::path(o_.cartd_exe);
  }

  // Runs `body`, printing its banner and time; the body returns its result line.
  template <typename Body>
  void Stage(const std::string& name, Body body) {
    ++stage_;
    std::printf("== %d/%d %s\n", stage_, stage_count_, name.c_str());
    std::fflush(stdout);
    const auto t0 = SteadyClock::now();
    std::string result = body();
    const double s = std::chrono::duration<double>(SteadyClock::now() - t0).count();
    std::printf("   %s (%.0f s)\n", result.c_str(), s);
    std::fflush(stdout);
    times_.push_back({name, s, result});
  }

  // Runs `soi ARGS...`: stdout to DIR/logs/<log>.out, stderr (its progress) to the terminal.
  // Fails the demo when the stage fails, naming the command and its output file.
  void RunSoi(const std::string& log, const std::vector<std::string>& args) {
    const fs::path out = out_ / "logs" / (log + ".out");
    Result<int> rc = RunToEnd(soi_, args, out, "");
    std::string line = "soi";
    for (const std::string& a : args) line += " " + a;
    if (!rc.ok()) Fail(kCommand, kExitCannotOpen, line + ": " + rc.status().message());
    if (*rc != 0)
      Fail(kCommand, kExitOutputError,
           "'" + line + "' failed (exit " + std::to_string(*rc) + "); see " + out.string());
  }

  DemoOptions o_;
  fs::path out_, soi_, sim_exe_, cartd_exe_;
  int stage_ = 0, stage_count_ = 0;
  std::vector<StageTime> times_;
};

std::string ReadFile(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream f(p);
  if (!f) Fail(kCommand, kExitCannotOpen, "cannot read " + p.string());
  try {
    return nlohmann::json::parse(f);
  } catch (const nlohmann::json::exception& e) {
    Fail(kCommand, kExitCorrupt, p.string() + ": " + e.what());
  }
}

pb::Reply Call(cart::api::ApiClient& c, pb::Request req, const char* what) {
  Result<pb::Reply> r = c.Call(std::move(req));
  if (!r.ok()) Fail(kCommand, kExitOutputError, std::string(what) + ": " + r.status().message());
  return *r;
}

// Drives the zigzag run to its end as an operator would: a safety stop (a Modbus transaction
// lost on a busy machine, say) is cleared, the drive re-armed and enabled, and the run resumed
// from its last covered row, as long as that makes progress. Returns the final status.
pb::Status CaptureRun(cart::api::ApiClient& c, double spacing) {
  pb::Request acquire;
  acquire.mutable_acquire_control()->set_force(false);
  Call(c, acquire, "acquire control");
  pb::Request enable;
  enable.mutable_enable();
  Call(c, enable, "enable");
  pb::Request start;
  start.mutable_start_run()->set_run_name("capture");
  start.mutable_start_run()->mutable_zigzag()->set_row_spacing_m(spacing);
  Call(c, start, "start run");
  int recoveries = 0;
  std::uint32_t rows_at_recovery = 0;
  std::unique_ptr<ProgressReporter> rows;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    Result<pb::Status> st = c.GetStatus();
    if (!st.ok()) Fail(kCommand, kExitOutputError, "cart status: " + st.status().message());
    if (!rows && st->rows_total() > 0)
      rows = std::make_unique<ProgressReporter>("capture rows", st->rows_total());
    if (rows) rows->Set(st->rows_done());
    if (st->run() == pb::RUN_STATE_DONE) {
      if (rows) rows->Finish();
      return *st;
    }
    if (st->run() != pb::RUN_STATE_STOPPED && st->run() != pb::RUN_STATE_PAUSED) continue;
    std::fprintf(
        stderr, "   the run %s (%s); recovering: re-arm, enable, resume\n",
        st->run() == pb::RUN_STATE_PAUSED ? "paused" : "stopped",
        (st->run() == pb::RUN_STATE_PAUSED ? st->stop_reason() : st->run_end_reason()).c_str());
    // Gives up only when recoveries stop making progress: a loaded machine may lose a Modbus
    // transaction every few rows, a broken setup loses them all.
    if (st->rows_done() > rows_at_recovery) recoveries = 0;
    rows_at_recovery = st->rows_done();
    if (++recoveries > 10)
      Fail(kCommand, kExitOutputError,
           "the capture run did not complete: 10 recoveries without a new row");
    pb::Request rearm;
    rearm.mutable_rearm();
    pb::Request resume;
    if (st->run() == pb::RUN_STATE_PAUSED) {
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
        std::fprintf(stderr, "   %s refused: %s; trying again\n", what,
                     r.status().message().c_str());
        std::this_thread::sleep_for(std::chrono::seconds(1));
        break;
      }
    }
  }
}

std::string CartConfig(const DemoOptions& o, const fs::path& scene_file, const fs::path& out,
                       const fs::path& run_dir, double spacing) {
  std::ostringstream y;
  y << "# soi-cartd for the demo: every device is the simulator's.\n"
    << "format_version: 1\nname: demo-cart\n"
    << "scene: " << scene_file.string() << "\n"
    << "fiducials: {map: " << (out / "fiducial-survey.yaml").string() << "}\n"
    << "data_dir: " << (out / "runs").string() << "\n"
    << "clock: sim\n"
    << "sim: {socket: " << (run_dir / "sim.sock").string() << "}\n"
    << "drive: {type: zlac8015d, transport: rtu, device: " << (run_dir / "drive").string()
    << ", baud: 115200, slave_id: 1, watchdog_ms: 500, response_timeout_ms: 250}\n"
    << "gpio: {type: sim, socket: " << (run_dir / "sim.sock").string() << "}\n"
    << "camera: {type: sim, pixel_format: rgb24}\n"
    << "api: {socket: " << (run_dir / "cartd.sock").string() << "}\n"
    << "capture: {jpeg_quality: 90, encoder_threads: 1, disk_reserve_mb: 256, free_space: sim}\n"
    << "safety: {run_requires_console_link: false}\n"
    // Faster than the paper's 7 in/s cart so the demo fits in minutes: 10 frames/s at 0.5 m/s
    // is still an image every 5 cm along a row.
    << "zigzag: {row_spacing_m: " << spacing
    << ", speed_m_s: 0.5, transit_speed_m_s: 0.4, turn_rate_deg_s: 60, accel_m_s2: 0.4}\n"
    << "preview: {hz: 5}\n"
    << "console: {port: " << o.console_port << ", token_file: " << (out / "console-token").string()
    << "}\n";
  return y.str();
}

// One escaper for every report (host/calibration/report.hpp).
std::string Html(const std::string& s) {
  return report::HtmlEscape(s);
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

// DIR/report.html: every figure the demo produced, by stage, with relative links so the folder
// can be moved or served as it is.
void WriteReport(const Demo& d, const fs::path& out, const std::string& title,
                 const scene::StagePlan& plan, const nlohmann::json& figures) {
  std::ofstream f(out / "report.html");
  if (!f) Fail(kCommand, kExitOutputError, "cannot write " + (out / "report.html").string());
  f << "<!doctype html>\n<html lang='en'><head><meta charset='utf-8'><title>" << Html(title)
    << "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;"
       "color:#222}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;"
       "text-align:left}img{max-width:100%;border:1px solid #ddd}h2{margin-top:1.6em}</style>"
       "</head><body>\n<h1>"
    << Html(title) << "</h1>\n";
  // First what ran, how long it took and its headline figure; the sections follow.
  f << "<h2>Stage times</h2>\n<table class='stages'><tr><th>stage</th><th>time</th>"
       "<th>result</th></tr>\n";
  double total = 0;
  for (const StageTime& t : d.times_) {
    f << "<tr><td>" << Html(t.name) << "</td><td>" << std::lround(t.seconds) << " s</td><td>"
      << Html(t.result) << "</td></tr>\n";
    total += t.seconds;
  }
  f << "<tr><th>total</th><th>" << std::lround(total) << " s</th><th></th></tr></table>\n";

  auto img = [&](const std::string& rel, const std::string& alt) {
    if (fs::exists(out / rel))
      f << "<figure><img src='" << rel << "' alt='" << Html(alt) << "'><figcaption>" << Html(alt)
        << "</figcaption></figure>\n";
  };
  f << "<h2>Capture</h2>\n";
  if (figures.contains("capture")) {
    const auto& c = figures["capture"];
    f << "<p>" << c.value("frames", 0) << " frames over " << c.value("rows", 0)
      << " rows, row spacing " << c.value("spacing_m", 0.0) << " m.</p>\n";
  }
  img("runs/capture/coverage.png", "coverage map: where images were captured");
  f << "<h2>Live pose against truth</h2>\n";
  if (figures.contains("live_pose")) {
    const auto& p = figures["live_pose"];
    f << "<p>position RMS " << Cell(p.value("position_rms_m", 0.0) * 1e3) << " mm, heading RMS "
      << Cell(p.value("heading_rms_deg", 0.0)) << " deg over " << p.value("frames", 0)
      << " frames.</p>\n";
  }
  img("pose-error.svg", "live pose error along the run");
  auto link = [&](const std::string& rel, const std::string& text) {
    if (fs::exists(out / rel)) f << "<p><a href='" << rel << "'>" << Html(text) << "</a></p>\n";
  };
  // A stage's summary as a two-column table of its numbers and words.
  auto table = [&](const nlohmann::json& j) {
    f << "<table>\n";
    for (const auto& [k, v] : j.items())
      if (v.is_primitive())
        f << "<tr><td>" << Html(k) << "</td><td>" << Html(Cell(v)) << "</td></tr>\n";
    f << "</table>\n";
  };
  if (figures.contains("bundle")) {
    f << "<h2>Bundle adjustment</h2>\n";
    if (figures.contains("bundle_pose")) {
      const auto& p = figures["bundle_pose"];
      f << "<p>Bundle-adjusted pose against truth: position RMS "
        << Cell(p.value("position_rms_m", 0.0) * 1e3) << " mm, heading RMS "
        << Cell(p.value("heading_rms_deg", 0.0)) << " deg over " << p.value("frames", 0)
        << " frames.</p>\n";
    }
    img("bundle-pose-error.svg", "bundle-adjusted pose error against truth along the run");
    link("calibration/bundle.html",
         "the bundle adjustment's report (residuals, cost against time)");
    table(figures["bundle"]);
  }
  if (figures.contains("error_model")) {
    f << "<h2>Error model</h2>\n";
    img("error-model/error_model.svg", "error-bound map: the path coloured by each image's bound");
    link("error-model/error_model.html", "the error model's report");
    table(figures["error_model"]);
  }
  if (figures.contains("compression")) {
    f << "<h2>Compression</h2>\n";
    table(figures["compression"]);
  }
  if (figures.contains("novel_views")) {
    f << "<h2>Novel views beside the true images</h2>\n<p>Reconstructed from the container "
         "through the prefetcher's cut (left) and the simulator's true image at the same "
         "viewpoint (right), along the scene's walk path.</p>\n";
    table(figures["novel_views"]["summary"]);
    f << "<table class='novel'><tr><th>viewpoint</th><th>reconstruction</th><th>truth</th>"
         "<th>PSNR</th></tr>\n";
    for (const auto& fr : figures["novel_views"]["frames"]) {
      if (!fr.contains("truth")) continue;
      f << "<tr><td>(" << fr.value("x", 0.0) << ", " << fr.value("y", 0.0)
        << ")</td><td><img src='novel-views/" << fr.value("file", "") << "' width='256'></td>"
        << "<td><img src='novel-views/" << fr.value("truth", "") << "' width='256'></td><td>"
        << Html(Cell(fr["psnr_db"])) << " dB</td></tr>\n";
    }
    f << "</table>\n";
  }
  if (figures.contains("walkthrough")) {
    f << "<h2>Walkthrough</h2>\n";
    if (fs::exists(out / "walkthrough.webm"))
      f << "<video src='walkthrough.webm' controls width='640'></video>\n";
    link("walkthrough/index.html", "every frame of the walkthrough");
    if (figures["walkthrough"].contains("prefetch")) {
      f << "<h2>Prefetching</h2>\n<p>The walkthrough walked in real time through the prefetcher's "
           "cut (a memory budget, a bandwidth-limited reader over the container). The paper's "
           "Table 3 measure: the mean distance from the viewer to the images each frame was made "
           "from, over the same for the nearest captured images (1.00: always the best "
           "images).</p>\n";
      table(figures["walkthrough"]["prefetch"]);
    }
  }
  f << "<h2>Stages the scene does not need</h2>\n<ul>\n";
  for (const scene::StageDecision& s : plan.Skipped())
    f << "<li>" << Html(s.ToString()) << "</li>\n";
  f << "</ul>\n";
  if (const auto missing = plan.NotImplemented(); !missing.empty()) {
    f << "<h2>Stages the scene needs that are not implemented</h2>\n<ul id='not-implemented'>\n";
    for (const scene::StageDecision& s : missing) f << "<li>" << Html(s.ToString()) << "</li>\n";
    f << "</ul>\n";
  }
  f << "</body></html>\n";
}

void RunDemo(const DemoOptions& options) {
  DemoOptions o = options;
  // --quick: the small office (a capture of about two minutes) unless a scene is named.
  if (o.scene.empty()) o.scene = o.quick ? "office" : "gallery";
  Result<fs::path> found = scene::FindScene(o.scene);
  if (!found.ok()) Fail(kCommand, kExitUsage, found.status().message());
  if (!fs::exists(*found)) Fail(kCommand, kExitUsage, "no scene file " + found->string());
  const fs::path scene_file = fs::absolute(*found);
  Result<scene::Scene> scene = scene::LoadScene(scene_file);
  if (!scene.ok()) Fail(kCommand, kExitCorrupt, scene.status().message());
  // Rows 1 m apart and an image every 5 cm along them: the density that fits the full demo in
  // about 15 minutes on 2 cores; --spacing 0.5 doubles the rows (and the capture time).
  const double spacing = o.spacing > 0 ? o.spacing : (o.quick ? 0.5 : 1.0);

  fs::path out = o.out;
  if (out.empty()) {
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(stamp, sizeof(stamp), "demo-%Y%m%d-%H%M%S", std::gmtime(&now));
    out = fs::path("out") / stamp;
  }
  std::error_code ec;
  fs::create_directories(out / "logs", ec);
  if (ec) Fail(kCommand, kExitOutputError, "cannot create " + out.string() + ": " + ec.message());
  out = fs::canonical(out);

  char self_buf[4096];
  const ssize_t n = readlink("/proc/self/exe", self_buf, sizeof(self_buf) - 1);
  if (n <= 0) Fail(kCommand, kExitCannotOpen, "cannot find this program (/proc/self/exe)");
  Demo d(o, out, fs::path(std::string(self_buf, static_cast<std::size_t>(n))));

  // Unix socket paths must stay short: they live in a private folder under /tmp.
  char tmpl[] = "/tmp/soi-demo.XXXXXX";
  if (!mkdtemp(tmpl)) Fail(kCommand, kExitOutputError, "cannot create a folder under /tmp");
  const fs::path run_dir = tmpl;
  struct RemoveDir {
    fs::path p;
    ~RemoveDir() {
      std::error_code e;
      fs::remove_all(p, e);
    }
  } remove_run_dir{run_dir};

  const scene::StagePlan plan = scene::PlanStages(scene->capabilities);
  d.stage_count_ = 10;
  std::printf("soi demo: scene %s, rows every %.2f m, output in %s\n", scene->name.c_str(), spacing,
              out.c_str());
  for (const scene::StageDecision& s : plan.NotImplemented())
    std::printf("soi demo: %s\n", s.ToString().c_str());
  nlohmann::json figures;

  std::optional<DemoProcess> sim, cartd;
  d.Stage("simulator (soi-sim: drive on a Modbus RTU pty, GPIO, ray-traced camera)", [&] {
    // The building's fiducial map as a survey records it (1 cm, 1 degree, one tag in twenty
    // misread): the only map the cart and the bundle see. What it got wrong stays in the log.
    const Result<int> surveyed = RunToEnd(
        d.sim_exe_, {"survey", scene_file.string(), "-o", (out / "fiducial-survey.yaml").string()},
        out / "logs" / "soi-sim-survey.out", out / "logs" / "soi-sim-survey.log");
    if (!surveyed.ok() || *surveyed != 0)
      Fail(kCommand, kExitOutputError,
           "soi-sim survey failed; see " + (out / "logs" / "soi-sim-survey.log").string());
    Result<DemoProcess> p = DemoProcess::Start(
        d.sim_exe_,
        {"--scene", scene_file.string(), "--modbus-pty", (run_dir / "drive").string(), "--control",
         (run_dir / "sim.sock").string(), "--camera-size",
         std::to_string(o.camera_size) + "x" + std::to_string(o.camera_size), "--camera-rate", "10",
         "--truth-log", (out / "truth.csv").string(), "--log-level", "warn"},
        out / "logs" / "soi-sim.out", out / "logs" / "soi-sim.log");
    if (!p.ok()) Fail(kCommand, kExitCannotOpen, p.status().message());
    sim = std::move(*p);
    const Status ready = sim->WaitForLine("soi-sim: ready", std::chrono::seconds(60));
    if (!ready.ok()) Fail(kCommand, kExitOutputError, "soi-sim: " + ready.message());
    return std::string("ready, ") + std::to_string(o.camera_size) +
           " px colour camera at 10 Hz; fiducials surveyed into fiducial-survey.yaml";
  });

  d.Stage("cart daemon (soi-cartd over Modbus RTU, tracking fiducials, capturing JPEG frames)",
          [&] {
            {
              std::ofstream cfg(out / "cart.yaml");
              cfg << CartConfig(o, scene_file, out, run_dir, spacing);
              if (!cfg)
                Fail(kCommand, kExitOutputError, "cannot write " + (out / "cart.yaml").string());
            }
            Result<DemoProcess> p =
                DemoProcess::Start(d.cartd_exe_, {"--config", (out / "cart.yaml").string()},
                                   out / "logs" / "soi-cartd.out", out / "logs" / "soi-cartd.log");
            if (!p.ok()) Fail(kCommand, kExitCannotOpen, p.status().message());
            cartd = std::move(*p);
            const Status ready = cartd->WaitForLine("soi-cartd: ready", std::chrono::seconds(60));
            if (!ready.ok()) Fail(kCommand, kExitOutputError, "soi-cartd: " + ready.message());
            // The operator console's login URL (a fresh token for each output folder).
            std::istringstream log(ReadFile(cartd->stderr_path()));
            for (std::string line; std::getline(log, line);) {
              const std::size_t at = line.find("console: http");
              if (at != std::string::npos) {
                std::printf("   operator console: %s\n", line.substr(at + 9).c_str());
                break;
              }
            }
            return std::string("ready");
          });

  d.Stage("automated zigzag capture run", [&] {
    auto c = cart::api::ApiClient::Connect((run_dir / "cartd.sock").string(), "soi-demo");
    if (!c.ok()) Fail(kCommand, kExitCannotOpen, "cart daemon: " + c.status().ToString());
    const pb::Status st = CaptureRun(**c, spacing);
    c->reset();
    cartd->Stop();  // flushes and closes the dataset
    cartd.reset();
    // The frames the dataset holds (the daemon's counters restart with each resumed leg).
    auto reader = dataset::DatasetReader::Open(out / "runs" / "capture" / "dataset");
    if (!reader.ok()) Fail(kCommand, kExitCorrupt, "the capture: " + reader.status().ToString());
    const std::size_t frames = (*reader)->frame_count();
    figures["capture"] = {{"frames", frames},
                          {"rows", st.rows_total()},
                          {"spacing_m", spacing},
                          {"end", st.run_end_reason()}};
    return std::to_string(frames) + " frames over " + std::to_string(st.rows_total()) + " rows";
  });

  const fs::path dataset = out / "runs" / "capture" / "dataset";
  d.Stage("check the capture and compare the live pose with the truth", [&] {
    d.RunSoi("dataset-check", {"dataset", "check", dataset.string()});
    sim->Stop();  // the truth log is complete once the simulator has flushed it
    sim.reset();
    d.RunSoi("eval-poses",
             {"eval", "poses", dataset.string(), "--truth", (out / "truth.csv").string(), "--svg",
              (out / "pose-error.svg").string(), "--json"});
    figures["live_pose"] = ReadJson(out / "logs" / "eval-poses.out");
    char line[160];
    std::snprintf(line, sizeof(line), "dataset checks clean; live pose RMS %.1f mm, %.3f deg",
                  figures["live_pose"].value("position_rms_m", 0.0) * 1e3,
                  figures["live_pose"].value("heading_rms_deg", 0.0));
    return std::string(line);
  });

  const fs::path calib = out / "calibration";
  d.Stage("offline tracking (soi track: every frame re-detected at full quality)", [&] {
    d.RunSoi("track", {"track", dataset.string(), "--threads", "2"});
    const nlohmann::json t =
        ReadJson(dataset / "detections-offline.json").value("summary", nlohmann::json());
    figures["tracking"] = t;
    char line[200];
    std::snprintf(line, sizeof(line),
                  "%d offline and %d live detections; corners agree to %.3f px RMS",
                  t.value("offline_detections", 0), t.value("live_detections", 0),
                  t.value("agreement", nlohmann::json::object()).value("rms_px", 0.0));
    return std::string(line);
  });

  d.Stage("bundle adjustment (soi bundle: poses and fiducials, Ceres)", [&] {
    d.RunSoi("bundle",
             {"bundle", dataset.string(), "--out", calib.string(), "--detections", "live-first"});
    const nlohmann::json b = ReadJson(calib / "bundle.json");
    figures["bundle"] = b.value("summary", nlohmann::json::object());
    d.RunSoi("eval-bundle",
             {"eval", "poses", dataset.string(), "--truth", (out / "truth.csv").string(), "--poses",
              (calib / "bundle.json").string(), "--svg", (out / "bundle-pose-error.svg").string(),
              "--json"});
    figures["bundle_pose"] = ReadJson(out / "logs" / "eval-bundle.out");
    char line[200];
    std::snprintf(line, sizeof(line),
                  "reprojection RMS %.3f px; pose RMS against truth %.1f mm, %.3f deg",
                  figures["bundle"].value("rms_px", 0.0),
                  figures["bundle_pose"].value("position_rms_m", 0.0) * 1e3,
                  figures["bundle_pose"].value("heading_rms_deg", 0.0));
    return std::string(line);
  });

  d.Stage("error model (soi error-model: the region of each image's centre of projection)", [&] {
    d.RunSoi("error-model",
             {"error-model", dataset.string(), "--out", (out / "error-model").string(), "--truth",
              (out / "truth.csv").string()});
    const nlohmann::json e = ReadJson(out / "error-model" / "error_model.json");
    figures["error_model"] = e.value("summary", nlohmann::json::object());
    const nlohmann::json& sm = figures["error_model"];
    char line[200];
    std::snprintf(line, sizeof(line),
                  "median bound %.1f mm (%.4f of the diagonal); true error within the bound for "
                  "%.1f %% of frames",
                  sm.value("bound_median_m", 0.0) * 1e3, sm.value("bound_median_of_diagonal", 0.0),
                  sm.value("true_error_within_bound", 0.0) * 100);
    return std::string(line);
  });

  d.Stage(
      "compression (soi compress: the multiresolution tree of reference and residual images)", [&] {
        d.RunSoi("compress",
                 {"compress", dataset.string(), "-o", (out / "sea.soi").string(), "--poses",
                  (calib / "bundle.json").string(), "--json", (out / "compress.json").string()});
        figures["compression"] = ReadJson(out / "compress.json");
        const nlohmann::json& c = figures["compression"];
        char line[200];
        std::snprintf(line, sizeof(line),
                      "%.1f:1 against raw RGB at a mean PSNR of %.2f dB (%zu images, %.2f MB)",
                      c.value("ratio", 0.0), c.value("mean_psnr", 0.0),
                      c.value("images", std::size_t{0}),
                      static_cast<double>(c.value("file_bytes", std::size_t{0})) / 1e6);
        return std::string(line);
      });

  d.Stage("novel views against the simulator's true images (soi render --truth)", [&] {
    d.RunSoi("render-truth", {"render", (out / "sea.soi").string(), "--path", scene_file.string(),
                              "--out", (out / "novel-views").string(), "--size", "512x512",
                              "--step", o.quick ? "1.0" : "2.0", "--truth"});
    const nlohmann::json r = ReadJson(out / "novel-views" / "frames.json");
    figures["novel_views"] = r;
    const nlohmann::json& sm = r["summary"];
    char line[200];
    std::snprintf(line, sizeof(line), "%d views, mean PSNR %.2f dB, SSIM %.3f against the truth",
                  sm.value("truth_frames_scored", 0), sm.value("mean_psnr_db", 0.0),
                  sm.value("mean_ssim", 0.0));
    return std::string(line);
  });

  d.Stage("walkthrough along the scene's path (soi render through the prefetcher, ffmpeg)", [&] {
    const fs::path walk = out / "walkthrough";
    // Walked at 1 m/s in real time with a 40 MB/s reader: the paper's Table 3 setting.
    const double step = o.quick ? 0.2 : 0.1, speed = 1.0;
    d.RunSoi("render-walk", {"render",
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
                             "40"});
    figures["walkthrough"] = ReadJson(walk / "frames.json")["summary"];
    // A video when ffmpeg is there (at the walk's own pace; VP9 in WebM, which browsers play
    // without H.264); the PNGs are the walkthrough either way.
    const Result<int> rc = RunToEnd(
        "ffmpeg",
        {"-y", "-loglevel", "error", "-framerate", std::to_string(std::lround(speed / step)), "-i",
         (walk / "frame_%05d.png").string(), "-c:v", "libvpx-vp9", "-deadline", "realtime",
         "-cpu-used", "8", "-b:v", "2M", "-pix_fmt", "yuv420p",
         (out / "walkthrough.webm").string()},
        out / "logs" / "ffmpeg.out", out / "logs" / "ffmpeg.log");
    const bool video = rc.ok() && *rc == 0;
    const nlohmann::json& pf = figures["walkthrough"].value("prefetch", nlohmann::json::object());
    char line[200];
    std::snprintf(line, sizeof(line),
                  "%d frames at %.1f m/s, trio distance ratio %.2f (Table 3), %d without images",
                  figures["walkthrough"].value("frames", 0), speed,
                  pf.value("trio_distance_ratio", 0.0), pf.value("frames_without_images", 0));
    return std::string(line) +
           (video ? ", walkthrough.webm" : " (no video: ffmpeg failed, see logs/ffmpeg.log)");
  });

  const std::string title = "Sea of Images demo: " + scene->name;
  WriteReport(d, out, title, plan, figures);
  {
    std::ofstream j(out / "figures.json");
    j << figures.dump(2) << "\n";
  }
  double total = 0;
  for (const StageTime& t : d.times_) total += t.seconds;
  std::printf("\nsoi demo: done in %.0f s. Open the report:\n  xdg-open %s\n", total,
              (out / "report.html").c_str());
  std::printf("or serve the folder: python3 -m http.server -d %s 8000\n", out.c_str());
  std::printf("Walk through the result (mouse and keys; --help for the options):\n  soi walk %s\n",
              (out / "sea.soi").c_str());
}

}  // namespace

void RegisterDemoCommands(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* demo = app.add_subcommand(
      "demo",
      "the main job on a simulated scene: capture, calibration, compression, walkthrough, report");
  demo->add_option(
      "--scene", o->scene,
      "built-in scene name (NAME.yaml on the scene path) or a scene file (default gallery)");
  demo->add_flag("--quick", o->quick, "a short run: the office scene unless --scene names one");
  demo->add_option("--spacing", o->spacing, "row spacing of the capture run (m)")
      ->check(CLI::PositiveNumber);
  demo->add_option("--out", o->out, "output folder (default out/demo-<time>)");
  demo->add_option("--sim", o->sim_exe,
                   "soi-sim to run (default: next to soi, in the build tree, or on PATH)");
  demo->add_option("--cartd", o->cartd_exe,
                   "soi-cartd to run (default: next to soi, in the build tree, or on PATH)");
  demo->add_option("--console-port", o->console_port, "operator console port (0: any free)");
  demo->add_option("--camera-size", o->camera_size, "camera image width and height (px)")
      ->check(CLI::Range(64, 2048));
  demo->callback([o] { RunDemo(*o); });
}

}  // namespace soi::cli
