// `soi demo [--scene NAME] [--quick] [--spacing M] [--out DIR]`: the main job on a simulated
// scene, end to end (host/demo/controller.hpp): soi-sim, soi-cartd driving an automated zigzag
// capture run, then each host stage as a `soi` subcommand of its own, timed, its figures
// gathered into DIR/report.html. This parses the flags, names this program as the stages' soi
// and prints the summary.
#include <unistd.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "commands.hpp"
#include "soi/host/demo/controller.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "demo";  // Fail's prefix: "soi demo: ..."

void Print(std::string_view line) {
  std::printf("%.*s\n", static_cast<int>(line.size()), line.data());
  std::fflush(stdout);
}

void Run(const demo::DemoRunOptions& options) {
  demo::DemoRunOptions o = options;
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
  if (n <= 0) Fail(kCommand, kExitCannotOpen, "cannot find this program (/proc/self/exe)");
  o.soi_exe.assign(self, static_cast<std::size_t>(n));
  o.print = Print;
  o.log = [](std::string_view line) {
    std::fprintf(stderr, "%.*s\n", static_cast<int>(line.size()), line.data());
  };
  auto s = demo::RunDemo(o);
  if (!s.ok()) Fail(kCommand, ExitCodeFor(s.status()), s.status().message());
  std::printf("\nsoi demo: done in %.0f s. Open the report:\n  xdg-open %s\n", s->total_s,
              s->report_path.c_str());
  std::printf("or serve the folder: python3 -m http.server -d %s 8000\n", s->out.c_str());
  if (!s->sea_path.empty())
    std::printf(
        "Walk through the result (mouse and keys; --help for the options):\n  soi walk %s\n",
        s->sea_path.c_str());
  if (!s->video_path.empty())
    std::printf("The spacetime trajectory:\n  %s\n", s->video_path.c_str());
}

}  // namespace

void RegisterDemoCommands(CLI::App& app) {
  auto o = std::make_shared<demo::DemoRunOptions>();
  CLI::App* demo = app.add_subcommand(
      "demo",
      "the main job on a simulated scene: capture, calibration, compression, walkthrough, report");
  demo->add_option(
      "--scene", o->scene,
      "built-in scene name (NAME.yaml on the scene path) or a scene file (default gallery)");
  demo->add_flag("--quick", o->quick, "a short run: the office scene unless --scene names one");
  demo->add_option("--spacing", o->spacing_m, "row spacing of the capture run (m)")
      ->check(CLI::PositiveNumber);
  demo->add_option("--out", o->out, "output folder (default out/demo-<time>)");
  demo->add_option("--sim", o->sim_exe,
                   "soi-sim to run (default: next to soi, in the build tree, or on PATH)");
  demo->add_option("--cartd", o->cartd_exe,
                   "soi-cartd to run (default: next to soi, in the build tree, or on PATH)");
  demo->add_option("--console-port", o->console_port, "operator console port (0: any free)");
  demo->add_option("--camera-size", o->camera_size, "camera image width and height (px)")
      ->check(CLI::Range(64, 2048));
  demo->add_flag("--real-time", o->real_time,
                 "run the simulator and the cart in real time, as a real cart runs (default: in "
                 "lockstep, as fast as the machine allows)");
  demo->add_flag("--dense,!--no-dense", o->dense,
                 "cover the scene's dense_capture areas again at their spacing (default: yes)");
  const std::map<std::string, demo::DemoRunOptions::Fiducials> fiducials = {
      {"auto", demo::DemoRunOptions::Fiducials::kAuto},
      {"scene", demo::DemoRunOptions::Fiducials::kScene},
      {"plan", demo::DemoRunOptions::Fiducials::kPlan}};
  demo->add_option("--fiducials", o->fiducials,
                   "the scene's tags checked for the cart's camera: auto (plan new ones when they "
                   "fall short), scene (keep them), plan (always plan)")
      ->transform(CLI::CheckedTransformer(fiducials, CLI::ignore_case));
  demo->callback([o] { Run(*o); });
}

}  // namespace soi::cli
