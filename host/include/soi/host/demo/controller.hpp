// The main job on a simulated scene, end to end (`soi demo`). soi-sim serves the scene's devices
// (the ZLAC8015D drive over Modbus RTU on a pty, GPIO, the ray-traced catadioptric camera),
// soi-cartd drives an automated zigzag capture run against it, and then each host stage runs as
// a `soi` subcommand of its own (so a stage of the demo is exactly what a user would type),
// timed, its figures gathered into OUT/figures.json and OUT/report.html.
//
// The scene's declared capabilities decide which stages run (scene/stages.hpp); the report says
// what was skipped and why, and which stages the scene needs that are not implemented. Every
// program runs as a process (process.hpp), so this library links no simulator.
//
// The command line parses into DemoRunOptions and prints the summary; the stages, their progress
// and the files are here. Not thread-safe; one demo at a time per output folder.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "soi/common/core/progress.hpp"
#include "soi/common/core/status.hpp"

namespace soi::demo {

struct DemoRunOptions {
  std::string scene;     // a built-in scene name or a scene file; empty: gallery, office if quick
  bool quick = false;    // a short run (the office unless `scene` names one, sparser views)
  double spacing_m = 0;  // capture row spacing; 0: 1 m, or 0.5 m if quick
  std::string out;       // output folder (created); empty: out/demo-<UTC time>
  std::string soi_exe;   // the `soi` program whose subcommands are the host stages
  // Empty: found next to soi_exe, where the build tree puts it, or on PATH.
  std::string sim_exe, cartd_exe;
  int console_port = 0;   // the operator console's port; 0: any free port
  int camera_size = 512;  // camera image width and height (px)
  // The cart's runs in real time (soi-cartd clock: sim on a real-time soi-sim) instead of in
  // lockstep (clock: lockstep: as fast as the machine allows; docs/cartd.md "Lockstep").
  bool real_time = false;
  // The capture covers the scene's dense_capture areas again at their spacing (false: --no-dense).
  bool dense = true;
  // The scene's fiducials against the cart's camera (soi plan-fiducials --check): kAuto plans
  // new ones when they are not enough for a capture, kScene keeps them whatever the check says,
  // kPlan always plans. The report says which and why.
  enum class Fiducials { kAuto, kScene, kPlan };
  Fiducials fiducials = Fiducials::kAuto;
  // Where the stage banners and results go, a line at a time (the terminal); none if empty.
  std::function<void(std::string_view line)> print;
  // Where the capture run's recoveries are told (stderr); none if empty.
  std::function<void(std::string_view line)> log;
  ProgressOutput progress = ProgressOutput::Stderr();

  Status Validate() const;  // Ok, or InvalidArgument naming the field
};

struct DemoStage {
  std::string name;
  double seconds = 0;
  std::string result;  // one line for the report
};

struct DemoRunSummary {
  std::string scene;  // the scene's name
  std::string out;    // the output folder, absolute
  double spacing_m = 0;
  std::vector<DemoStage> stages;
  double total_s = 0;
  std::string report_path, figures_path;
  std::string sea_path;    // the compressed sea ("" for a dynamic scene)
  std::string video_path;  // the spacetime trajectory (dynamic scenes)
};

Result<DemoRunSummary> RunDemo(const DemoRunOptions& options);

// The program `name` a demo runs, found relative to `self` (the running soi): next to it
// (installed, all programs share one bin/), then where the build tree puts it (`build_path`,
// relative to the build directory, two levels above host/cli/soi), then on PATH. NotFound names
// every place looked in.
Result<std::string> FindProgram(const std::string& name, const std::string& self,
                                const std::string& build_path);

}  // namespace soi::demo
