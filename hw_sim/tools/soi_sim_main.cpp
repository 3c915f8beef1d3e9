// soi-sim: the hardware simulator as a process (docs/simulator.md). It loads a scene, builds the
// world (drive, physics, GPIO, gamepad, battery), puts the drive on Modbus RTU (a pty) and/or
// TCP, serves the control socket, and runs the world in real time or in lockstep.
//
// Prints "soi-sim: ..." status lines on stdout (the bound TCP port, then "ready") so scripts and
// tests know when it serves. SIGTERM / SIGINT: a clean shutdown (threads joined, the pty link
// and the socket file removed, the truth log flushed), exit code 0.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "soi/common/camera/camera_compare.hpp"
#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/common/core/log.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/scene/find.hpp"
#include "soi/hw_sim/control/control_server.hpp"
#include "soi/hw_sim/dynamic/multi_video.hpp"
#include "soi/hw_sim/frames/camera_assembly.hpp"
#include "soi/hw_sim/frames/frame_stream.hpp"
#include "soi/hw_sim/objects/object_capture.hpp"
#include "soi/hw_sim/render/renderer.hpp"
#include "soi/hw_sim/world/survey.hpp"
#include "soi/hw_sim/world/world.hpp"

namespace {

using namespace soi;
using namespace soi::sim;

Result<geom::SE2d> ParseStart(const std::string& s) {
  std::vector<double> v;
  std::stringstream in(s);
  for (std::string part; std::getline(in, part, ',');) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(part, &used));
      if (used != part.size()) throw std::invalid_argument(part);
    } catch (const std::exception&) {
      return InvalidArgument("--start '" + s + "': '" + part + "' is not a number");
    }
  }
  if (v.size() != 3)
    return InvalidArgument("--start '" + s + "': expected x,y,theta (metres, degrees)");
  return geom::SE2d{v[0], v[1], v[2] * 3.14159265358979323846 / 180.0};
}

Result<std::pair<std::string, int>> ParseHostPort(const std::string& s) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0)
    return InvalidArgument("--modbus-tcp '" + s + "': expected HOST:PORT");
  try {
    std::size_t used = 0;
    const int port = std::stoi(s.substr(colon + 1), &used);
    if (used != s.size() - colon - 1 || port < 0 || port > 65535) throw std::out_of_range(s);
    return std::make_pair(s.substr(0, colon), port);
  } catch (const std::exception&) {
    return InvalidArgument("--modbus-tcp '" + s + "': port must be 0..65535");
  }
}

Result<std::pair<int, int>> ParseSize(const std::string& s) {
  const auto x = s.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument(s);
    std::size_t a = 0, b = 0;
    const int w = std::stoi(s.substr(0, x), &a);
    const int h = std::stoi(s.substr(x + 1), &b);
    if (a != x || b != s.size() - x - 1) throw std::invalid_argument(s);
    return std::make_pair(w, h);
  } catch (const std::exception&) {
    return InvalidArgument("--camera-size '" + s + "': expected WxH (pixels)");
  }
}

// "1,2": slave ids 1..247, no repeats.
Result<std::vector<int>> ParseDriveIds(const std::string& s) {
  std::vector<int> ids;
  std::stringstream in(s);
  for (std::string part; std::getline(in, part, ',');) {
    try {
      std::size_t used = 0;
      const int id = std::stoi(part, &used);
      if (used != part.size() || id < 1 || id > 247) throw std::out_of_range(part);
      for (int seen : ids)
        if (seen == id) return InvalidArgument("--drive-ids '" + s + "': " + part + " twice");
      ids.push_back(id);
    } catch (const std::exception&) {
      return InvalidArgument("--drive-ids '" + s + "': '" + part + "' is not a slave id 1..247");
    }
  }
  if (ids.empty()) return InvalidArgument("--drive-ids '" + s + "': expected ids like 1,2");
  return ids;
}

int Fail(const std::string& message) {
  std::cerr << "soi-sim: " << message << "\n";
  return 2;
}

// `soi-sim survey SCENE -o MAP.yaml`: the scene's fiducial map as a survey would record it
// (survey.hpp). The map goes to the file; what the survey got wrong (truth, for scoring) goes to
// stdout.
Status WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  if (!f.flush()) return IoError("cannot write " + path);
  return Status::Ok();
}

// A built-in scene name or a scene file, looked up in `scenes_dir` first, loaded.
Result<scene::Scene> FindAndLoadScene(const std::string& scene_arg, const std::string& scenes_dir) {
  std::vector<std::filesystem::path> first_dirs;
  if (!scenes_dir.empty()) first_dirs.emplace_back(scenes_dir);
  SOI_ASSIGN_OR_RETURN(const std::filesystem::path path, scene::FindScene(scene_arg, first_dirs));
  return scene::LoadScene(path);
}

int RunSurvey(int argc, char** argv) {
  CLI::App app{"soi-sim survey: a surveyed fiducial map of a scene (docs/fiducial-map.md)"};
  std::string scene_arg, out_path, scenes_dir;
  SurveyOptions o;
  std::vector<double> blunder_range{o.blunder_min_m, o.blunder_max_m};
  app.add_option("scene", scene_arg, "built-in scene name or scene file")->required();
  app.add_option("-o,--output", out_path, "the map file to write (YAML)")->required();
  app.add_option("--scenes-dir", scenes_dir, "look up scene names here first");
  app.add_option("--sigma-m", o.sigma_position_m, "position error, 1-sigma per axis (metres)");
  app.add_option("--sigma-deg", o.sigma_normal_deg, "facing error, 1-sigma per axis (degrees)");
  app.add_option("--blunder-fraction", o.blunder_fraction,
                 "fraction of tags mis-recorded (at least one when above 0)");
  app.add_option("--blunder-m", blunder_range, "mis-recording range MIN MAX (metres)")
      ->expected(2)
      ->delimiter(',');
  app.add_option("--seed", o.seed, "random seed");
  CLI11_PARSE(app, argc, argv);
  o.blunder_min_m = blunder_range[0];
  o.blunder_max_m = blunder_range[1];

  Result<scene::Scene> sc = FindAndLoadScene(scene_arg, scenes_dir);
  if (!sc.ok()) return Fail(sc.status().message());
  Result<SimulatedSurvey> survey = SurveyScene(*sc, o);
  if (!survey.ok()) return Fail(survey.status().message());
  if (Status s = WriteText(out_path, fiducial::FiducialSurveyYaml(survey->survey)); !s.ok())
    return Fail(s.message());
  std::printf("soi-sim survey: %zu fiducials of '%s' -> %s (sigma %.3g m, %.3g deg)\n",
              survey->errors.size(), sc->name.c_str(), out_path.c_str(), o.sigma_position_m,
              o.sigma_normal_deg);
  std::printf(
      "# truth, for scoring: what the survey got wrong\n# family id position_error_m "
      "normal_error_deg blunder\n");
  for (const SurveyError& e : survey->errors)
    std::printf("%s %d %.4f %.3f %s\n", std::string(scene::TagFamilyName(e.family)).c_str(), e.id,
                e.position_error_m, e.normal_error_deg, e.blunder ? "blunder" : "-");
  return 0;
}

// `soi-sim object-capture SCENE --object NAME --out DIR`: an object filmed for close-ups
// (object_capture.hpp), the directory `soi close-up` reads.
int RunObjectCapture(int argc, char** argv) {
  CLI::App app{"soi-sim object-capture: an object filmed for close-ups (docs/vdgm.md)"};
  std::string scene_arg, out_dir, scenes_dir, size = "320x240";
  ObjectCaptureOptions o;
  app.add_option("scene", scene_arg, "built-in scene name or scene file")->required();
  app.add_option("--object", o.object, "the scene object to film")->required();
  app.add_option("--out", out_dir, "the capture directory to write")->required();
  app.add_option("--scenes-dir", scenes_dir, "look up scene names here first");
  app.add_option("--size", size, "image size WxH");
  app.add_option("--focal", o.focal_px, "focal length, pixels");
  app.add_option("--rings", o.rings, "rings of input cameras");
  app.add_option("--per-ring", o.per_ring, "input cameras per ring");
  app.add_option("--radius", o.radius_m, "input cameras' distance from the object (m)");
  app.add_option("--users", o.users, "user cameras (AR views) on a ring");
  app.add_option("--user-distance", o.user_distance_m, "user cameras' distance (m)");
  app.add_option("--user-elevation", o.user_elevation_deg, "user cameras' elevation (deg)");
  app.add_option("--seed", o.rough.seed, "seed of the rough mesh's degradation");
  CLI11_PARSE(app, argc, argv);
  if (std::sscanf(size.c_str(), "%dx%d", &o.width, &o.height) != 2)
    return Fail("--size " + size + ": expected WxH, e.g. 320x240");
  Result<scene::Scene> sc = FindAndLoadScene(scene_arg, scenes_dir);
  if (!sc.ok()) return Fail(sc.status().message());
  ProgressReporter progress("object capture", o.rings * o.per_ring + o.users);
  const Status st = CaptureObject(*sc, o, out_dir, [&](int done, int) { progress.Set(done); });
  progress.Finish();
  if (!st.ok()) return Fail(st.message());
  std::printf(
      "soi-sim object-capture: '%s' of '%s', %d views and %d user cameras -> %s (poses: "
      "the simulator's, an oracle)\n",
      o.object.c_str(), sc->name.c_str(), o.rings * o.per_ring, o.users, out_dir.c_str());
  return 0;
}

// `soi-sim multi-video SCENE --out DIR`: a dynamic scene filmed by unsynchronised video cameras
// (multi_video.hpp), the directory `soi spacetime` reads.
int RunMultiVideo(int argc, char** argv) {
  CLI::App app{
      "soi-sim multi-video: a dynamic scene filmed by a rig of video cameras with audio "
      "(docs/spacetime.md)"};
  std::string scene_arg, out_dir, scenes_dir, size, layout = "arc";
  MultiVideoOptions o;
  size = std::to_string(o.width) + "x" + std::to_string(o.height);
  bool no_audio = false, no_travel = false;
  app.add_option("scene", scene_arg, "built-in scene name or scene file (dynamic: true)")
      ->required();
  app.add_option("--out", out_dir, "the capture directory to write")->required();
  app.add_option("--scenes-dir", scenes_dir, "look up scene names here first");
  app.add_option("--layout", layout, "arc, row or grid");
  app.add_option("--cameras", o.cameras, "cameras of an arc or a row");
  app.add_option("--rows", o.grid_rows, "rows of a grid");
  app.add_option("--columns", o.grid_cols, "columns of a grid");
  app.add_option("--spacing", o.spacing_deg, "degrees between neighbours, seen from the target");
  app.add_option("--distance", o.distance_m, "cameras' distance from the target (m)");
  app.add_option("--size", size, "image size WxH");
  app.add_option("--focal", o.focal_px, "focal length, pixels (0: a 60 degree field)");
  app.add_option("--fps", o.fps, "frame rate of every camera");
  app.add_option("--duration", o.duration_s, "seconds of video per camera");
  app.add_option("--max-start-offset", o.max_start_offset_s,
                 "cameras start at random times in [0, this] s");
  app.add_flag("--synchronized", o.synchronized, "every camera starts at 0 (exact time planes)");
  app.add_option("--gain-sigma", o.gain_sigma, "colour gain spread per channel");
  app.add_option("--offset-sigma", o.offset_sigma, "colour offset spread (full scale)");
  app.add_option("--misalign", o.misalign_deg, "aiming error, degrees (1 sigma)");
  app.add_option("--probes", o.probes, "novel (view, time) truth images");
  app.add_option("--spp", o.samples_per_pixel, "samples per pixel");
  app.add_flag("--no-audio", no_audio, "videos without audio tracks");
  app.add_flag("--no-travel-time", no_travel, "the clap reaches every camera at once");
  app.add_option("--seed", o.seed, "seed of the rig's errors and noise");
  CLI11_PARSE(app, argc, argv);
  if (std::sscanf(size.c_str(), "%dx%d", &o.width, &o.height) != 2)
    return Fail("--size " + size + ": expected WxH, e.g. 480x288");
  Result<RigLayout> l = RigLayoutFromName(layout);
  if (!l.ok()) return Fail("--layout: " + l.status().message());
  o.layout = *l;
  // The default start spread shrinks for short videos (it must stay under half of them).
  if (app.count("--max-start-offset") == 0)
    o.max_start_offset_s = std::min(o.max_start_offset_s, o.duration_s / 4);
  o.audio = !no_audio;
  o.travel_time = !no_travel;
  if (Status v = o.Validate(); !v.ok()) return Fail(v.message());
  Result<scene::Scene> sc = FindAndLoadScene(scene_arg, scenes_dir);
  if (!sc.ok()) return Fail(sc.status().message());
  const int frames = static_cast<int>(std::floor(o.duration_s * o.fps + 1e-9));
  ProgressReporter progress("multi-video", o.CameraCount() * frames + o.probes);
  const Status st = CaptureMultiVideo(*sc, o, out_dir, [&](int done, int) { progress.Set(done); });
  progress.Finish();
  if (!st.ok()) return Fail(st.message());
  std::printf("soi-sim multi-video: '%s', %s of %d cameras, %d frames each at %g Hz -> %s\n",
              sc->name.c_str(), layout.c_str(), o.CameraCount(), frames, o.fps, out_dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::strcmp(argv[1], "survey") == 0) return RunSurvey(argc - 1, argv + 1);
  if (argc > 1 && std::strcmp(argv[1], "object-capture") == 0)
    return RunObjectCapture(argc - 1, argv + 1);
  if (argc > 1 && std::strcmp(argv[1], "multi-video") == 0)
    return RunMultiVideo(argc - 1, argv + 1);
  CLI::App app{"soi-sim: the Sea of Images hardware simulator"};
  app.footer(
      "Also: soi-sim survey SCENE -o MAP.yaml, the scene's fiducial map as a survey records it "
      "(soi-sim survey --help); soi-sim object-capture SCENE --object NAME --out DIR, an object "
      "filmed for close-ups (soi-sim object-capture --help); soi-sim multi-video SCENE --out DIR, "
      "a "
      "dynamic scene filmed by unsynchronised video cameras (soi-sim multi-video --help).");
  std::string scene_arg, modbus_pty, modbus_tcp, control, start_arg, truth_log;
  std::string scenes_dir;
  std::string log_level = "info";
  std::vector<std::string> faults;
  bool lockstep = false;
  std::uint64_t seed = 1;
  std::string camera_size;
  std::string camera_file, script_arg, render_ahead_dir, drive_ids_arg;
  bool render_ahead = false;
  std::size_t render_ahead_memory_mb = 4096;
  std::uint64_t camera_seed = 0;
  std::string camera_assembly = "typical", camera_truth;
  std::uint64_t assembly_seed = 0;
  FrameStreamOptions camera;
  app.add_option("--scene", scene_arg,
                 "built-in scene name (NAME.yaml on the scene path) or a scene file")
      ->required();
  app.add_option("--scenes-dir", scenes_dir,
                 "look up scene names here first (then SOI_SCENES_PATH, then share/soi/scenes)");
  app.add_option("--modbus-pty", modbus_pty, "symlink to create to the drive's RTU pty");
  app.add_option("--modbus-tcp", modbus_tcp, "Modbus TCP address HOST:PORT (port 0: any free)");
  app.add_option("--control", control, "control socket path (Unix SOCK_SEQPACKET)");
  app.add_flag("--lockstep", lockstep, "time moves only on StepTo/StepBy from a control client");
  app.add_option("--fault", faults, "a fault command, \"failure ...\" (repeatable)");
  app.add_option("--start", start_arg, "start pose x,y,theta (metres, metres, degrees)");
  app.add_option("--seed", seed, "random seed (slip, encoder noise, CRC errors, frame faults)");
  app.add_option("--truth-log", truth_log, "write the true pose history (.csv, else JSON lines)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  app.add_option("--camera-rate", camera.rate_hz, "camera frame rate (Hz)");
  app.add_option("--camera-size", camera_size, "camera image size WxH (pixels)");
  app.add_option("--camera-slots", camera.slots, "frames in the shared-memory ring");
  app.add_option("--camera", camera_file,
                 "camera spec YAML (model, width, height, parameters): the true camera as given");
  app.add_option("--camera-assembly", camera_assembly,
                 "without --camera: typical (the nominal paraboloid assembled with a real mirror "
                 "and lens's tolerances) or ideal (the nominal exactly)");
  auto* assembly_seed_opt = app.add_option("--camera-assembly-seed", assembly_seed,
                                           "which typical assembly (default --seed)");
  app.add_option("--camera-truth", camera_truth,
                 "write the true camera spec (YAML) here, for scoring a calibration");
  app.add_option("--camera-spp", camera.render.samples_per_pixel, "samples per pixel");
  app.add_option("--camera-read-noise", camera.render.read_noise,
                 "read noise (std dev on the linear signal in [0, 1])");
  app.add_option("--camera-shot-noise", camera.render.shot_noise,
                 "shot noise (variance per unit of linear signal)");
  app.add_option("--camera-vignetting", camera.render.vignetting,
                 "vignetting: signal * (1 - V r^2), r over half the smaller side");
  app.add_option("--camera-exposure-us", camera.default_exposure_us,
                 "exposure when StartCamera gives none (10000 = shutter 1)");
  app.add_option("--camera-gain", camera.default_gain, "gain when StartCamera gives none");
  auto* seed_opt = app.add_option("--camera-seed", camera_seed,
                                  "base of the frame noise seeds (default --seed)");
  app.add_option("--script", script_arg,
                 "scripted motion (benchmark mode): a pose file 't x y theta_deg' or 'walk'");
  app.add_flag("--render-ahead", render_ahead,
               "render every frame of the script before serving (needs --script)");
  app.add_option("--render-ahead-memory-mb", render_ahead_memory_mb,
                 "memory budget of the render-ahead cache (MiB)");
  app.add_option("--render-ahead-dir", render_ahead_dir,
                 "file-backed render-ahead cache in this directory (runs larger than RAM)");
  app.add_option("--drive-ids", drive_ids_arg,
                 "slave ids on the bus, the cart's drive first, e.g. 1,2 (default 1)");
  CLI11_PARSE(app, argc, argv);

  LogConfig log_config;
  log_config.level = log_level;
  if (Status s = ConfigureLogging(log_config); !s.ok()) return Fail(s.message());
  auto log = GetLogger("sim");

  std::vector<std::filesystem::path> first_dirs;
  if (!scenes_dir.empty()) first_dirs.emplace_back(scenes_dir);
  const Result<std::filesystem::path> scene_path = scene::FindScene(scene_arg, first_dirs);
  if (!scene_path.ok()) return Fail(scene_path.status().message());
  if (!std::filesystem::exists(*scene_path))
    return Fail("scene '" + scene_arg + "': no file " + scene_path->string());
  Result<scene::Scene> scene = scene::LoadScene(*scene_path);
  if (!scene.ok()) return Fail(scene.status().message());

  WorldOptions options;
  options.lockstep = lockstep;
  options.seed = seed;
  if (!start_arg.empty()) {
    auto start = ParseStart(start_arg);
    if (!start.ok()) return Fail(start.status().message());
    options.start = *start;
  }
  if (!camera_file.empty()) {
    auto spec = camera::LoadCameraSpec(camera_file);
    if (!spec.ok()) return Fail("--camera: " + spec.status().message());
    camera.spec = *spec;
    camera.width = spec->width;
    camera.height = spec->height;
  }
  if (!camera_size.empty()) {
    auto size = ParseSize(camera_size);
    if (!size.ok()) return Fail(size.status().message());
    if (!camera_file.empty() && *size != std::make_pair(camera.width, camera.height)) {
      return Fail("--camera-size " + camera_size + ": differs from the size in --camera " +
                  camera_file + " (" + std::to_string(camera.width) + "x" +
                  std::to_string(camera.height) + ")");
    }
    std::tie(camera.width, camera.height) = *size;
  } else if (camera_file.empty()) {
    camera.width = camera.height = 512;
  }
  if (camera_file.empty()) {
    // No spec given: the nominal paraboloid as a real assembly makes it.
    std::string report;
    auto assembled =
        AssembledNominalCamera(camera.width, camera.height, camera_assembly,
                               assembly_seed_opt->count() > 0 ? assembly_seed : seed, &report);
    if (!assembled.ok()) return Fail("--camera-assembly: " + assembled.status().message());
    camera.spec = *assembled;
    if (!report.empty()) std::fprintf(stderr, "soi-sim: camera: %s\n", report.c_str());
  } else if (assembly_seed_opt->count() > 0 || camera_assembly != "typical") {
    return Fail("--camera-assembly: not with --camera (that file is the true camera)");
  }
  if (!camera_truth.empty()) {
    if (Status s = WriteText(camera_truth, camera::CameraSpecToYaml(camera.spec)); !s.ok())
      return Fail("--camera-truth: " + s.message());
  }
  if (seed_opt->count() > 0) camera.seed = camera_seed;
  if (!drive_ids_arg.empty()) {
    auto ids = ParseDriveIds(drive_ids_arg);
    if (!ids.ok()) return Fail(ids.status().message());
    options.drive_slave_id = ids->front();
    options.spare_drive_ids.assign(ids->begin() + 1, ids->end());
  }
  if (!script_arg.empty()) {
    auto script = script_arg == "walk" ? MotionScript::FromWalkPath(*scene)
                                       : MotionScript::LoadFile(script_arg);
    if (!script.ok()) return Fail("--script: " + script.status().message());
    if (!start_arg.empty()) return Fail("--start: not with --script (the script sets the pose)");
    options.script = std::make_shared<const MotionScript>(std::move(script).value());
  }
  if (render_ahead && !options.script) return Fail("--render-ahead: needs --script");
  if (render_ahead && control.empty())
    return Fail("--render-ahead: needs --control (frames are served on the control socket)");
  if (!render_ahead_dir.empty() && !render_ahead)
    return Fail("--render-ahead-dir: needs --render-ahead");
  if (Status s = camera.Validate(); !s.ok()) return Fail("--camera: " + s.message());
  std::vector<FaultCommand> fault_commands;
  for (const std::string& f : faults) {
    auto parsed = ParseFaultCommand(f);
    if (!parsed.ok()) return Fail("--fault: " + parsed.status().message());
    fault_commands.push_back(*parsed);
  }

  // Signals are taken by sigwait below; block them before any thread starts so none of the
  // workers receives them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto world_or = World::Create(*scene, options);
  if (!world_or.ok()) return Fail(world_or.status().message());
  std::unique_ptr<World> world = std::move(world_or).value();
  world->SetPowerLossHandler([](const std::vector<int>& pids) {
    for (int pid : pids) ::kill(pid, SIGKILL);
    // Power loss: no flushing, no unlinking, no goodbye.
    ::kill(::getpid(), SIGKILL);
  });
  if (!truth_log.empty()) {
    if (Status s = world->OpenTruthLog(truth_log); !s.ok()) return Fail(s.message());
  }
  for (const FaultCommand& f : fault_commands) {
    if (Status s = world->Inject(f); !s.ok()) return Fail("--fault: " + s.message());
  }

  if (!modbus_pty.empty()) {
    RtuOptions rtu;
    rtu.link_path = modbus_pty;
    if (Status s = world->modbus().StartRtu(rtu); !s.ok())
      return Fail("--modbus-pty " + modbus_pty + ": " + s.message());
    std::cout << "soi-sim: modbus-pty " << modbus_pty << std::endl;
  }
  if (!modbus_tcp.empty()) {
    auto hp = ParseHostPort(modbus_tcp);
    if (!hp.ok()) return Fail(hp.status().message());
    if (Status s = world->modbus().StartTcp(hp->first, hp->second); !s.ok())
      return Fail("--modbus-tcp " + modbus_tcp + ": " + s.message());
    std::cout << "soi-sim: modbus-tcp " << hp->first << ":" << world->modbus().tcp_port()
              << std::endl;
  }

  std::unique_ptr<SceneRenderer> renderer;
  std::unique_ptr<FrameStream> frames;
  std::unique_ptr<ControlServer> server;
  if (!control.empty()) {
    auto r = SceneRenderer::Create(world->scene());
    if (r.ok()) {
      renderer = std::move(r).value();
    } else {
      log->warn("no renderer for RenderAt: {}", r.status().message());
    }
    if (!renderer && render_ahead) return Fail("--render-ahead: no renderer for this scene");
    if (renderer) {
      auto f = FrameStream::Create(*world, *renderer, camera);
      if (!f.ok()) return Fail("--camera: " + f.status().message());
      frames = std::move(f).value();
      if (render_ahead) {
        std::optional<std::filesystem::path> dir;
        if (!render_ahead_dir.empty()) dir = render_ahead_dir;
        if (Status s = frames->RenderAhead(render_ahead_memory_mb << 20, dir); !s.ok())
          return Fail(s.message());
        std::cout << "soi-sim: render-ahead " << frames->cached_frames() << " frames" << std::endl;
        // Real time starts once the frames are ready, not while they were being rendered.
        world->RestartClock();
      }
      if (!lockstep) {
        if (Status s = frames->StartRealTime(); !s.ok()) return Fail(s.message());
      }
    }
    server = std::make_unique<ControlServer>(*world, renderer.get(), frames.get());
    if (Status s = server->Start(control); !s.ok()) return Fail("--control: " + s.message());
    std::cout << "soi-sim: control " << control << std::endl;
  }

  // Real time: the world follows the steady clock one physics tick at a time.
  std::atomic<bool> stop{false};
  std::thread loop;
  if (!lockstep) {
    loop = std::thread([&] {
      Clock& clock = world->clock();
      const std::int64_t tick = world->options().physics_tick_ns;
      std::int64_t next = world->now_ns() + tick;
      while (!stop.load()) {
        clock.SleepUntil(next);
        world->AdvanceTo(clock.NowNs());
        next += tick;
        // After a stall (a slow machine), catch up without a burst of sleeps.
        if (next < clock.NowNs()) next = clock.NowNs() + tick;
      }
    });
  }
  log->info("scene '{}' ({}), {} obstacle segments, {}", world->scene().name, scene_path->string(),
            world->obstacle_count(), lockstep ? "lockstep" : "real time");
  std::cout << "soi-sim: ready" << std::endl;

  int sig = 0;
  sigwait(&signals, &sig);
  log->info("signal {}: shutting down", sig);
  stop = true;
  if (loop.joinable()) loop.join();
  if (server) server->Stop();
  frames.reset();  // joins the render thread
  world->modbus().Stop();
  world->CloseTruthLog();
  return 0;
}
