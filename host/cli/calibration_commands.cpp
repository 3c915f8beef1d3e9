// `soi calibrate intrinsics DIR --out OUTDIR` and `soi bundle DIR --out OUTDIR`: calibration
// and bundle adjustment of a capture dataset (docs/calibration.md). Each writes a JSON result
// and an HTML report (residual histogram, cost against time) and shows progress on stderr.
#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/common/camera/camera_compare.hpp"
#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/host/calibration/bundle.hpp"
#include "soi/host/calibration/image_circle.hpp"
#include "soi/host/calibration/intrinsics.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/calibration/report.hpp"
#include "soi/host/track/offline_tracker.hpp"

extern char** environ;

namespace soi::cli {
namespace {

using namespace soi::calib;

// `--detections`: live (the records'), offline (DIR's `soi track` file) or a file's path.
CalibrationProblem LoadOrFail(const char* group, const std::string& dir, double sigma_px,
                              const std::string& detections) {
  DatasetLoadOptions lo;
  lo.detection_sigma_px = sigma_px;
  track::DetectionsFile file;
  std::map<std::uint64_t, std::vector<dataset::FiducialDetection>> live_first;
  if (detections != "live") {
    const bool from_dataset = detections == "offline" || detections == "live-first";
    const std::filesystem::path path =
        from_dataset ? track::DefaultDetectionsPath(dir) : std::filesystem::path(detections);
    auto f = track::ReadDetectionsFile(path);
    if (!f.ok()) {
      Fail(group, kExitCannotOpen,
           f.status().ToString() + (detections == "offline" ? " (run `soi track` first)" : ""));
    }
    file = std::move(f).value();
    lo.detections = &file.by_frame;
    if (detections == "live-first") {
      // The cart's corners come from patches rectified to the tag's plane; the full-frame
      // re-detection fits straight edges to the mirror's curved image of a tag, which biases
      // its corners (measured against rendered truth: the tag about 1 % small and its centre
      // 0.1-0.2 px outward). So the live corners where the cart found the tag, the offline
      // ones only for tags it missed.
      auto reader = dataset::DatasetReader::Open(dir);
      if (!reader.ok()) {
        Fail(group, kExitCannotOpen,
             "cannot read dataset " + dir + ": " + reader.status().ToString());
      }
      long long added = 0;
      for (size_t k = 0; k < (*reader)->frame_count(); ++k) {
        const dataset::FrameRecord& r = (*reader)->record(k);
        std::vector<dataset::FiducialDetection>& out = live_first[r.frame_number];
        out = r.detections;
        const auto it = file.by_frame.find(r.frame_number);
        if (it == file.by_frame.end()) continue;
        for (const dataset::FiducialDetection& d : it->second) {
          const bool have = std::any_of(out.begin(), out.end(), [&](const auto& l) {
            return l.family_id == d.family_id && l.tag_id == d.tag_id;
          });
          if (!have) {
            out.push_back(d);
            ++added;
          }
        }
      }
      lo.detections = &live_first;
      std::fprintf(stderr, "soi %s: live detections first, %lld tags only the offline pass found\n",
                   group, added);
    }
    std::fprintf(stderr, "soi %s: detections from %s (%lld offline, %lld live)\n", group,
                 path.string().c_str(), static_cast<long long>(file.offline),
                 static_cast<long long>(file.live));
  }
  auto p = LoadProblem(dir, lo);
  if (!p.ok())
    Fail(group, kExitCannotOpen, "cannot read dataset " + dir + ": " + p.status().ToString());
  if (p->rejected.total() > 0) {
    std::fprintf(stderr,
                 "soi %s: %lld corner observations rejected (%lld not finite, %lld of unknown "
                 "tags, %lld bad sigma or index)\n",
                 group, static_cast<long long>(p->rejected.total()),
                 static_cast<long long>(p->rejected.non_finite),
                 static_cast<long long>(p->rejected.unknown_fiducial),
                 static_cast<long long>(p->rejected.bad_sigma + p->rejected.bad_index));
  }
  if (p->observations.empty()) Fail(group, kExitCannotOpen, dir + ": no fiducial corners to use");
  return std::move(p).value();
}

void WriteOrFail(const char* group, const std::filesystem::path& path, const std::string& text) {
  const Status s = report::WriteTextFile(path, text);
  if (!s.ok()) Fail(group, kExitOutputError, s.ToString());
}

void MakeOutDir(const char* group, const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) Fail(group, kExitOutputError, "cannot create " + out + ": " + ec.message());
}

struct IntrinsicsArgs {
  std::vector<std::string> dirs;
  std::string out;
  std::vector<std::string> models = {"paraboloid", "paraboloid_nontelecentric", "mei"};
  double sigma_px = 0.5;
  double planar_weight = 1.0;
  int max_iterations = 200;
  std::string detections = "live";
  bool fixed_fiducials = false;
  std::string truth_camera;
  double rim_margin_px = 2.0;
  bool keep_field = false;
};

// The mirror's image circle from the first run's frames, and every fit's field held inside it
// (image_circle.hpp says why); what it did goes into intrinsics.json's "image_circle".
nlohmann::json LimitFieldsToImageCircle(const IntrinsicsArgs& a, IntrinsicsResult* r) {
  ProgressReporter progress("image circle", 40);
  Result<ImageCircle> c = MeasureImageCircle(a.dirs.front(), 40, {}, [&](int done, int total) {
    progress.Set(done);
    if (done == total) progress.Finish();
  });
  if (!c.ok()) {
    // The fits stand without it (their fields as fitted); the frames could not be read.
    std::printf("image circle: not measured (%s); the fits' fields are kept\n",
                c.status().ToString().c_str());
    return {{"found", false}, {"why_not", c.status().ToString()}};
  }
  nlohmann::json j = {{"found", c->found}, {"frames", c->frames}, {"threshold", c->threshold}};
  if (!c->found) {
    j["why_not"] = c->why_not;
    std::printf("image circle: not measured (%s); the fits' fields are kept\n", c->why_not.c_str());
    return j;
  }
  j.update({{"cx", c->cx},
            {"cy", c->cy},
            {"radius_px", c->radius_px},
            {"rms_px", c->rms_px},
            {"rim_points", c->rim_points},
            {"rim_points_total", c->rim_points_total},
            {"margin_px", a.rim_margin_px}});
  std::printf(
      "image circle: centre (%.2f, %.2f), radius %.2f px (%d of %d rim points, %.2f px RMS, %d "
      "frames)\n",
      c->cx, c->cy, c->radius_px, c->rim_points, c->rim_points_total, c->rms_px, c->frames);
  for (ModelFit& f : r->fits) {
    Result<FieldLimit> l =
        LimitFieldToImageCircle(&f.spec, *c, f.spec.width, f.spec.height, a.rim_margin_px);
    if (!l.ok()) {
      std::printf("%s: field kept (%s)\n", f.model.c_str(), l.status().message().c_str());
      j["fields"][f.model] = {{"kept", l.status().message()}};
      continue;
    }
    j["fields"][f.model] = {{"max_field_angle_deg", l->max_field_angle_deg},
                            {"was_deg", l->was_deg},
                            {"overshoot_px", l->overshoot_px}};
    if (l->reduced) {
      std::printf(
          "%s: field %.2f deg reached %.1f px past the image circle (less %.1f px); limited to "
          "%.2f deg\n",
          f.model.c_str(), l->was_deg, l->overshoot_px, a.rim_margin_px, l->max_field_angle_deg);
    }
  }
  return j;
}

void RunIntrinsics(const IntrinsicsArgs& a) {
  const char* group = "calibrate intrinsics";
  IntrinsicsOptions o;
  o.models = a.models;
  o.planar_weight = a.planar_weight;
  o.max_iterations = a.max_iterations;
  o.free_fiducials = !a.fixed_fiducials;
  if (const Status s = o.Validate(); !s.ok()) Fail(group, kExitUsage, s.message());
  // Scoring only: the simulator's true camera never enters the fit.
  std::optional<camera::CameraSpec> truth;
  if (!a.truth_camera.empty()) {
    Result<camera::CameraSpec> t = camera::LoadCameraSpec(a.truth_camera);
    if (!t.ok()) Fail(group, kExitCannotOpen, "--truth-camera: " + t.status().message());
    truth = *t;
  }
  // Several runs of one cart: one camera fitted to all of them (each run its own poses and
  // surveyed tags).
  std::vector<CalibrationProblem> runs;
  for (const std::string& dir : a.dirs) {
    runs.push_back(LoadOrFail(group, dir, a.sigma_px, a.detections));
    std::fprintf(stderr, "soi %s: %s: %zu frames, %zu fiducials, %zu corners\n", group, dir.c_str(),
                 runs.back().frames.size(), runs.back().fiducials.size(),
                 runs.back().observations.size());
  }
  auto merged = MergeRuns(runs, a.dirs);
  if (!merged.ok()) Fail(group, kExitCannotOpen, merged.status().message());
  const CalibrationProblem& p = *merged;
  MakeOutDir(group, a.out);
  if (a.dirs.size() > 1) {
    std::fprintf(stderr, "soi %s: %zu runs: %zu frames, %zu fiducials, %zu corners\n", group,
                 a.dirs.size(), p.frames.size(), p.fiducials.size(), p.observations.size());
  }
  // One bar over all models' iterations (each model may stop early).
  ProgressReporter progress("calibrate", static_cast<int64_t>(a.max_iterations * o.models.size()));
  int64_t done = 0;
  std::string stage;
  o.on_iteration = [&](const CostSample& c) {
    if (c.stage != stage) {
      if (!stage.empty()) done = (done / a.max_iterations + 1) * a.max_iterations;
      stage = c.stage;
    }
    progress.Set(done + c.iteration);
  };
  IntrinsicsResult r;
  try {
    r = CalibrateIntrinsics(p, o);
  } catch (const std::invalid_argument& e) {
    Fail(group, kExitCannotOpen, e.what());
  }
  progress.Set(progress.total());
  progress.Finish();
  std::printf("%s", r.ComparisonTable().c_str());
  const nlohmann::json circle = a.keep_field
                                    ? nlohmann::json{{"found", false}, {"why_not", "--keep-field"}}
                                    : LimitFieldsToImageCircle(a, &r);
  const std::filesystem::path out(a.out);
  nlohmann::json j = IntrinsicsToJson(r);
  j["image_circle"] = circle;
  for (std::size_t i = 0; i < r.fits.size(); ++i) {
    const ModelFit& f = r.fits[i];
    for (const ModelFit::PriorOutlier& po : f.prior_outliers) {
      std::printf(
          "%s: fiducial %s %d lies %.3f m from its surveyed position (an outlier of the "
          "survey)\n",
          f.model.c_str(), po.family.c_str(), po.id, po.moved_m);
    }
    // The spec as a file the cart config names (camera.model: FILE).
    const std::filesystem::path spec_file = out / ("camera-" + f.model + ".yaml");
    WriteOrFail(group, spec_file, camera::CameraSpecToYaml(f.spec));
    j["fits"][i]["camera_file"] = spec_file.filename().string();
    if (!truth) continue;
    const Result<camera::CameraDifference> fit_err = camera::CompareCameras(f.spec, *truth);
    const Result<camera::CameraDifference> start_err = camera::CompareCameras(p.camera, *truth);
    if (!fit_err.ok() || !start_err.ok()) {
      Fail(group, kExitUsage,
           "--truth-camera: " + (fit_err.ok() ? start_err : fit_err).status().message());
    }
    std::printf(
        "%s: %.3f px RMS (%.2f px at most) from the true camera; the spec it started "
        "from, %.3f px (scored against the simulator's truth)\n",
        f.model.c_str(), fit_err->rms_px, fit_err->max_px, start_err->rms_px);
    j["fits"][i]["against_truth"] = {{"rms_px", fit_err->rms_px},
                                     {"max_px", fit_err->max_px},
                                     {"start_rms_px", start_err->rms_px}};
  }
  // The camera a cart should use: the converged fit with the lowest reprojection RMS.
  const ModelFit* best = nullptr;
  for (const ModelFit& f : r.fits) {
    if (f.converged && (!best || f.rms_px < best->rms_px)) best = &f;
  }
  if (best) {
    WriteOrFail(group, out / "camera.yaml", camera::CameraSpecToYaml(best->spec));
    j["chosen"] = best->model;
    std::printf(
        "camera.yaml: the %s fit (the lowest RMS of the converged fits); name it as "
        "camera.model in the cart's config\n",
        best->model.c_str());
  } else {
    std::printf("no fit converged: no camera.yaml written\n");
  }
  WriteOrFail(group, out / "intrinsics.json", j.dump(2) + "\n");
  WriteOrFail(group, out / "intrinsics.html", IntrinsicsReportHtml(r));
  std::printf("wrote %s and %s\n", (out / "intrinsics.json").string().c_str(),
              (out / "intrinsics.html").string().c_str());
}

struct BundleArgs {
  std::string dir, out, intrinsics, model = "paraboloid_nontelecentric";
  std::string strategy = "joint", solver = "auto", loss = "huber", gauge = "priors";
  std::string detections = "live";
  double sigma_px = 0.5, loss_scale = 3.0, planar_weight = 1.0;
  bool no_odometry = false, fixed_fiducials = false;
  int covariance_frames = 20, max_iterations = 50, rounds = 30;
};

// The camera from `soi calibrate intrinsics` output: the fit of `model`.
camera::CameraSpec IntrinsicsFromFile(const char* group, const std::string& path,
                                      const std::string& model) {
  std::ifstream in(path);
  if (!in) Fail(group, kExitCannotOpen, "cannot read " + path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    Fail(group, kExitCannotOpen, path + ": not JSON: " + e.what());
  }
  if (!j.contains("fits") || !j["fits"].is_array()) {
    Fail(group, kExitCannotOpen,
         path +
             ": field \"fits\": expected the list `soi calibrate "
             "intrinsics` writes");
  }
  for (const nlohmann::json& f : j["fits"]) {
    if (!f.is_object() || f.value("model", "") != model) continue;
    auto spec = camera::CameraSpecFromJson(f.value("camera_intrinsics", nlohmann::json()),
                                           path + ": camera_intrinsics");
    if (!spec.ok()) Fail(group, kExitCannotOpen, spec.status().ToString());
    return spec.value();
  }
  Fail(group, kExitCannotOpen, path + ": no fit of model " + model);
}

void RunBundle(const BundleArgs& a) {
  const char* group = "bundle";
  BundleOptions o;
  auto strategy = ParseBundleStrategy(a.strategy);
  if (!strategy.ok()) Fail(group, kExitUsage, "--strategy: " + strategy.status().message());
  o.strategy = *strategy;
  auto solver = ParseLinearSolver(a.solver);
  if (!solver.ok()) Fail(group, kExitUsage, "--solver: " + solver.status().message());
  o.linear_solver = *solver;
  auto loss = ParseRobustLoss(a.loss);
  if (!loss.ok()) Fail(group, kExitUsage, "--loss: " + loss.status().message());
  o.loss = *loss;
  if (a.gauge == "priors") {
    o.gauge = Gauge::kFiducialPriors;
  } else if (a.gauge == "first-pose") {
    o.gauge = Gauge::kFirstPose;
  } else {
    Fail(group, kExitUsage, "--gauge: expected priors or first-pose, got " + a.gauge);
  }
  o.loss_scale = a.loss_scale;
  o.planar_weight = a.planar_weight;
  o.use_odometry = !a.no_odometry;
  o.fit_fiducials = !a.fixed_fiducials;
  o.covariance_frames = a.covariance_frames;
  o.max_iterations = a.max_iterations;
  o.alternation_rounds = a.rounds;
  if (const Status s = o.Validate(); !s.ok()) Fail(group, kExitUsage, s.message());
  CalibrationProblem p = LoadOrFail(group, a.dir, a.sigma_px, a.detections);
  if (!a.intrinsics.empty()) p.camera = IntrinsicsFromFile(group, a.intrinsics, a.model);
  MakeOutDir(group, a.out);
  std::fprintf(stderr, "soi bundle: %zu frames, %zu fiducials, %zu corners, camera %s\n",
               p.frames.size(), p.fiducials.size(), p.observations.size(), p.camera.model.c_str());
  const int64_t steps =
      o.strategy == BundleStrategy::kJoint ? o.max_iterations : 2 * o.alternation_rounds + 1;
  ProgressReporter progress("bundle", steps);
  int64_t step = 0;
  o.on_iteration = [&](const CostSample& c) {
    step = o.strategy == BundleStrategy::kJoint ? c.iteration : step + 1;
    progress.Set(std::min(step, steps));
  };
  BundleResult r;
  try {
    r = BundleAdjust(p, o);
  } catch (const std::invalid_argument& e) {
    Fail(group, kExitCannotOpen, e.what());
  }
  progress.Set(steps);
  progress.Finish();
  std::printf("%s\n", r.summary.BriefReport().c_str());
  const std::filesystem::path out(a.out);
  WriteOrFail(group, out / "bundle.json", BundleToJson(p, r).dump(2) + "\n");
  WriteOrFail(group, out / "bundle.html", BundleReportHtml(r));
  std::printf("wrote %s and %s\n", (out / "bundle.json").string().c_str(),
              (out / "bundle.html").string().c_str());
  if (!r.summary.usable) Fail(group, kExitCorrupt, "the solve failed: " + r.summary.message);
}

struct BatchArgs {
  std::vector<std::string> dirs;
  std::vector<std::string> truths;  // one soi-sim truth log per run, optional
  std::string out, strategy = "joint", model = "paraboloid_nontelecentric";
  bool track = false;
  int threads = 2;
  double sigma_px = 0.5, pixel_bound = 1.0, fiducial_bound = 0.01;
  int error_model_step = 1;
};

// One step of the batch: this executable again with `args` (the same code as run by hand),
// its output going to `log`. Returns the exit status.
int RunStep(const std::vector<std::string>& args, const std::filesystem::path& log) {
  std::vector<char*> argv;
  std::string self = "/proc/self/exe";
  argv.push_back(self.data());
  std::vector<std::string> copy = args;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, self.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return 127;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

nlohmann::json ReadJsonOr(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return nullptr;
  }
}

// A run's name in the output: its directory, or the parent's for `.../<run>/dataset`.
std::string RunName(const std::string& dir, std::vector<std::string>* used) {
  std::filesystem::path p = std::filesystem::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  std::string name = p.filename().string();
  if (name == "dataset" && p.has_parent_path()) name = p.parent_path().filename().string();
  if (name.empty()) name = "run";
  std::string unique = name;
  for (int k = 2; std::find(used->begin(), used->end(), unique) != used->end(); ++k)
    unique = name + "-" + std::to_string(k);
  used->push_back(unique);
  return unique;
}

void RunBatch(const BatchArgs& a) {
  const char* group = "calibrate batch";
  if (!a.truths.empty() && a.truths.size() != a.dirs.size()) {
    Fail(group, kExitUsage,
         fmt::format("--truth: {} logs for {} runs (one per run, in order)", a.truths.size(),
                     a.dirs.size()));
  }
  MakeOutDir(group, a.out);
  const std::filesystem::path out(a.out);
  std::vector<std::string> names, used;
  for (const std::string& d : a.dirs) names.push_back(RunName(d, &used));
  const std::string threads = std::to_string(a.threads);
  const std::string sigma = fmt::format("{}", a.sigma_px);
  const std::string detections = a.track ? "offline" : "live";
  // Steps: track per run, one intrinsic fit over all runs, bundle and error model per run.
  const std::int64_t steps = static_cast<std::int64_t>(a.dirs.size()) * (a.track ? 3 : 2) + 1;
  ProgressReporter progress("calibrate batch", steps);
  std::vector<std::string> failures;
  auto step = [&](const std::string& what, const std::vector<std::string>& args,
                  const std::filesystem::path& log) {
    const int rc = RunStep(args, log);
    progress.Add();
    if (rc != 0) failures.push_back(fmt::format("{}: exit {} (see {})", what, rc, log.string()));
    return rc == 0;
  };
  std::vector<bool> ok(a.dirs.size(), true);
  for (std::size_t i = 0; i < a.dirs.size(); ++i) {
    MakeOutDir(group, (out / names[i]).string());
    if (a.track) {
      ok[i] = step(names[i] + " track", {"track", a.dirs[i], "--threads", threads},
                   out / names[i] / "track.log");
    }
  }
  std::vector<std::string> intr = {"calibrate", "intrinsics"};
  for (std::size_t i = 0; i < a.dirs.size(); ++i)
    if (ok[i]) intr.push_back(a.dirs[i]);
  intr.insert(intr.end(), {"--out", (out / "intrinsics").string(), "--sigma-px", sigma,
                           "--detections", detections, "--models", "paraboloid," + a.model});
  const bool have_intrinsics =
      intr.size() > 2 + 8 && step("intrinsics", intr, out / "intrinsics.log");
  for (std::size_t i = 0; i < a.dirs.size(); ++i) {
    if (!ok[i]) continue;
    std::vector<std::string> b = {
        "bundle",       a.dirs[i],  "--out",      (out / names[i]).string(),
        "--strategy",   a.strategy, "--sigma-px", sigma,
        "--detections", detections};
    if (have_intrinsics) {
      b.insert(b.end(), {"--intrinsics", (out / "intrinsics" / "intrinsics.json").string(),
                         "--model", a.model});
    }
    const bool bundled = step(names[i] + " bundle", b, out / names[i] / "bundle.log");
    std::vector<std::string> e = {"error-model",
                                  a.dirs[i],
                                  "--out",
                                  (out / names[i]).string(),
                                  "--pixel-bound",
                                  fmt::format("{}", a.pixel_bound),
                                  "--fiducial-bound",
                                  fmt::format("{}", a.fiducial_bound),
                                  "--step",
                                  std::to_string(a.error_model_step),
                                  "--threads",
                                  threads};
    // The bound is taken around what the run's calibration produced: the bundle's poses and
    // fiducials and the camera fitted over all runs (the live poses and the dataset's camera
    // only where those steps failed).
    if (bundled) e.insert(e.end(), {"--poses", (out / names[i] / "bundle.json").string()});
    if (have_intrinsics) {
      e.insert(e.end(), {"--intrinsics", (out / "intrinsics" / "intrinsics.json").string(),
                         "--model", a.model});
    }
    if (!a.truths.empty()) e.insert(e.end(), {"--truth", a.truths[i]});
    step(names[i] + " error model", e, out / names[i] / "error_model.log");
  }
  progress.Finish();

  // The summary table, from what each step wrote.
  nlohmann::json rows = nlohmann::json::array();
  std::string table =
      fmt::format("{:<16} {:>7} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9} {:>9}\n", "run", "frames",
                  "live det", "offl det", "agree px", "RMS px", "bound mm", "p95 mm", "in bound");
  std::string html =
      "<table><tr><th>run</th><th>frames</th><th>live detections</th><th>offline "
      "detections</th><th>live/offline corner RMS px</th><th>bundle RMS px</th><th>bound median "
      "mm</th><th>bound p95 mm</th><th>true error within bound</th><th>reports</th></tr>\n";
  for (std::size_t i = 0; i < a.dirs.size(); ++i) {
    const nlohmann::json t =
        a.track ? ReadJsonOr(track::DefaultDetectionsPath(a.dirs[i])) : nullptr;
    const nlohmann::json b = ReadJsonOr(out / names[i] / "bundle.json");
    const nlohmann::json e = ReadJsonOr(out / names[i] / "error_model.json");
    const auto num = [](const nlohmann::json& j, std::initializer_list<const char*> path) {
      const nlohmann::json* p = &j;
      for (const char* k : path) {
        if (!p->is_object() || !p->contains(k)) return std::nan("");
        p = &(*p)[k];
      }
      return p->is_number() ? p->get<double>() : std::nan("");
    };
    const double frames = num(b, {"summary", "frames"});
    const double live = num(t, {"summary", "live_detections"});
    const double offline = num(t, {"summary", "offline_detections"});
    const double agree = num(t, {"summary", "agreement", "rms_px"});
    const double rms = num(b, {"summary", "rms_px"});
    const double median = num(e, {"summary", "bound_median_m"}) * 1e3;
    const double p95 = num(e, {"summary", "bound_p95_m"}) * 1e3;
    const double within = num(e, {"summary", "true_error_within_bound"}) * 100;
    const auto cell = [](double v, int digits) {
      return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : std::string("-");
    };
    table += fmt::format("{:<16} {:>7} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9} {:>9}\n", names[i],
                         cell(frames, 0), cell(live, 0), cell(offline, 0), cell(agree, 3),
                         cell(rms, 3), cell(median, 1), cell(p95, 1),
                         std::isfinite(within) ? cell(within, 1) + " %" : "-");
    html += fmt::format(
        "<tr><td>{0}</td><td>{1}</td><td>{2}</td><td>{3}</td><td>{4}</td><td>{5}</td><td>{6}</td>"
        "<td>{7}</td><td>{8}</td><td><a href=\"{0}/bundle.html\">bundle</a> <a "
        "href=\"{0}/error_model.html\">error model</a></td></tr>\n",
        report::HtmlEscape(names[i]), cell(frames, 0), cell(live, 0), cell(offline, 0),
        cell(agree, 3), cell(rms, 3), cell(median, 1), cell(p95, 1), cell(within, 1));
    rows.push_back({{"run", names[i]},
                    {"dataset", a.dirs[i]},
                    {"frames", frames},
                    {"live_detections", live},
                    {"offline_detections", offline},
                    {"corner_agreement_rms_px", agree},
                    {"bundle_rms_px", rms},
                    {"bound_median_mm", median},
                    {"bound_p95_mm", p95},
                    {"true_error_within_bound", within / 100}});
  }
  html +=
      "</table>\n<p>One camera fitted to every run: <a "
      "href=\"intrinsics/intrinsics.html\">intrinsics</a>.</p>\n";
  for (const std::string& f : failures) html += "<p>failed: " + report::HtmlEscape(f) + "</p>\n";
  std::printf("%s", table.c_str());
  nlohmann::json summary = {{"runs", rows},
                            {"failures", failures},
                            {"intrinsics", have_intrinsics ? "intrinsics/intrinsics.json" : ""}};
  for (auto& r : summary["runs"]) {
    for (auto& [k, v] : r.items())
      if (v.is_number() && !std::isfinite(v.get<double>())) v = nullptr;
  }
  WriteOrFail(group, out / "batch.json", summary.dump(2) + "\n");
  WriteOrFail(group, out / "batch.html", report::HtmlPage("Calibration of several runs", html));
  std::printf("wrote %s and %s\n", (out / "batch.json").string().c_str(),
              (out / "batch.html").string().c_str());
  for (const std::string& f : failures) std::fprintf(stderr, "soi %s: %s\n", group, f.c_str());
  if (!failures.empty()) Fail(group, kExitCorrupt, fmt::format("{} steps failed", failures.size()));
}

}  // namespace

void RegisterCalibrationCommands(CLI::App& app) {
  CLI::App* cal = app.add_subcommand("calibrate", "Calibrate the camera from a capture dataset");
  cal->require_subcommand(1);
  auto ia = std::make_shared<IntrinsicsArgs>();
  CLI::App* intr = cal->add_subcommand(
      "intrinsics",
      "Fit the ideal, non-telecentric and Mei models with the poses to the fiducial corners");
  intr->add_option("dirs", ia->dirs, "Dataset directories (several runs: one camera for all)")
      ->required();
  intr->add_option("--out", ia->out, "Output directory (intrinsics.json, intrinsics.html)")
      ->required();
  intr->add_option("--models", ia->models, "Models to fit")->delimiter(',');
  intr->add_option("--sigma-px", ia->sigma_px, "Corner detection sigma, pixels")
      ->check(CLI::PositiveNumber);
  intr->add_option("--planar-weight", ia->planar_weight,
                   "Weight of the planar-motion prior on the poses (0: off)");
  intr->add_option("--max-iterations", ia->max_iterations, "Solver iterations per model")
      ->check(CLI::PositiveNumber);
  intr->add_option(
      "--detections", ia->detections,
      "live (the records'), offline (`soi track`'s file in the dataset), live-first (the "
      "records', and the file's for tags the cart missed) or a file");
  intr->add_flag("--fixed-fiducials", ia->fixed_fiducials,
                 "Hold the fiducials at their surveyed poses (a target known exactly); default: "
                 "free under the survey's robust prior");
  intr->add_option("--truth-camera", ia->truth_camera,
                   "The simulator's true camera spec (soi-sim --camera-truth), to score each fit");
  intr->add_option("--rim-margin", ia->rim_margin_px,
                   "Pixels inside the measured image circle that each fit's field keeps clear of")
      ->check(CLI::NonNegativeNumber);
  intr->add_flag("--keep-field", ia->keep_field,
                 "Keep each fit's field limit as fitted (default: held inside the image circle "
                 "measured from the frames)");
  intr->callback([ia] { RunIntrinsics(*ia); });

  auto bt = std::make_shared<BatchArgs>();
  CLI::App* batch = cal->add_subcommand(
      "batch",
      "Several runs of one cart: track, one intrinsic fit over all, bundle and error model per "
      "run, a summary table");
  batch->add_option("dirs", bt->dirs, "Dataset directories")->required();
  batch->add_option("--out", bt->out, "Output directory (batch.json, batch.html, one per run)")
      ->required();
  batch->add_flag("--track", bt->track,
                  "Detect offline first (soi track) and calibrate on the merged detections");
  batch->add_option("--truth", bt->truths, "soi-sim truth logs, one per run in order");
  batch->add_option("--strategy", bt->strategy, "Bundle strategy: joint or alternation");
  batch->add_option("--model", bt->model, "Camera model fitted and used by the bundles");
  batch->add_option("--sigma-px", bt->sigma_px, "Corner detection sigma, pixels")
      ->check(CLI::PositiveNumber);
  batch->add_option("--pixel-bound", bt->pixel_bound, "Error model: detection bound, px");
  batch->add_option("--fiducial-bound", bt->fiducial_bound, "Error model: fiducial bound, m");
  batch->add_option("--error-model-step", bt->error_model_step, "Error model: every N-th frame")
      ->check(CLI::Range(1, 1000000));
  batch->add_option("--threads", bt->threads, "Threads per step")->check(CLI::Range(1, 256));
  batch->callback([bt] { RunBatch(*bt); });

  auto ba = std::make_shared<BundleArgs>();
  CLI::App* bundle =
      app.add_subcommand("bundle", "Bundle-adjust the poses and fiducials of a capture dataset");
  bundle->add_option("dir", ba->dir, "Dataset directory")->required();
  bundle->add_option("--out", ba->out, "Output directory (bundle.json, bundle.html)")->required();
  bundle->add_option("--intrinsics", ba->intrinsics,
                     "intrinsics.json from `soi calibrate intrinsics` (default: the dataset's)");
  bundle->add_option("--model", ba->model, "Which fit of --intrinsics to use");
  bundle->add_option("--strategy", ba->strategy, "joint or alternation");
  bundle->add_option("--solver", ba->solver, "auto, dense_schur, sparse_schur, iterative_schur");
  bundle->add_option("--loss", ba->loss, "Robust loss: none, huber, cauchy");
  bundle->add_option("--loss-scale", ba->loss_scale, "Robust loss scale, in detection sigmas");
  bundle->add_option("--gauge", ba->gauge, "priors (fiducial priors) or first-pose");
  bundle->add_option("--sigma-px", ba->sigma_px, "Corner detection sigma, pixels")
      ->check(CLI::PositiveNumber);
  bundle->add_option("--planar-weight", ba->planar_weight, "Planar-motion prior weight (0: off)");
  bundle->add_flag("--no-odometry", ba->no_odometry, "Leave the wheel odometry out");
  bundle->add_flag("--fixed-fiducials", ba->fixed_fiducials,
                   "Hold the fiducials at the surveyed map (only the poses are adjusted)");
  bundle->add_option("--covariance-frames", ba->covariance_frames,
                     "Frames whose marginal covariance is computed (-1: all, 0: none)");
  bundle->add_option("--max-iterations", ba->max_iterations, "Joint solver iterations");
  bundle->add_option("--rounds", ba->rounds,
                     "Alternation: the most rounds (it stops earlier once converged)");
  bundle->add_option(
      "--detections", ba->detections,
      "live (the records'), offline (`soi track`'s file in the dataset), live-first (the "
      "records', and the file's for tags the cart missed) or a file");
  bundle->callback([ba] { RunBundle(*ba); });
}

}  // namespace soi::cli
