// `soi calibrate intrinsics DIR --out OUTDIR` and `soi bundle DIR --out OUTDIR`: calibration
// and bundle adjustment of a capture dataset (docs/calibration.md). Each writes a JSON result
// and an HTML report (residual histogram, cost against time) and shows progress on stderr.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/host/calibration/bundle.hpp"
#include "soi/host/calibration/intrinsics.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/calibration/report.hpp"
#include "soi/host/track/offline_tracker.hpp"

namespace soi::cli {
namespace {

using namespace soi::calib;

[[noreturn]] void Fail(const char* group, int code, const std::string& message) {
  std::fprintf(stderr, "soi %s: %s\n", group, message.c_str());
  throw CLI::RuntimeError(code);
}

// `--detections`: live (the records'), offline (DIR's `soi track` file) or a file's path.
CalibrationProblem LoadOrFail(const char* group, const std::string& dir, double sigma_px,
                              const std::string& detections) {
  DatasetLoadOptions lo;
  lo.detection_sigma_px = sigma_px;
  track::DetectionsFile file;
  if (detections != "live") {
    const std::filesystem::path path = detections == "offline" ? track::DefaultDetectionsPath(dir)
                                                               : std::filesystem::path(detections);
    auto f = track::ReadDetectionsFile(path);
    if (!f.ok()) {
      Fail(group, kExitCannotOpen,
           f.status().ToString() + (detections == "offline" ? " (run `soi track` first)" : ""));
    }
    file = std::move(f).value();
    lo.detections = &file.by_frame;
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
  const Status s = WriteTextFile(path, text);
  if (!s.ok()) Fail(group, kExitOutputError, s.ToString());
}

void MakeOutDir(const char* group, const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) Fail(group, kExitOutputError, "cannot create " + out + ": " + ec.message());
}

struct IntrinsicsArgs {
  std::string dir, out;
  std::vector<std::string> models = {"paraboloid", "paraboloid_nontelecentric", "mei"};
  double sigma_px = 0.5;
  double planar_weight = 1.0;
  int max_iterations = 200;
  std::string detections = "live";
};

void RunIntrinsics(const IntrinsicsArgs& a) {
  const char* group = "calibrate intrinsics";
  IntrinsicsOptions o;
  o.models = a.models;
  o.planar_weight = a.planar_weight;
  o.max_iterations = a.max_iterations;
  std::string why;
  if (!o.IsValid(&why)) Fail(group, kExitUsage, why);
  const CalibrationProblem p = LoadOrFail(group, a.dir, a.sigma_px, a.detections);
  MakeOutDir(group, a.out);
  std::fprintf(stderr, "soi %s: %zu frames, %zu fiducials, %zu corners\n", group, p.frames.size(),
               p.fiducials.size(), p.observations.size());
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
  const std::filesystem::path out(a.out);
  WriteOrFail(group, out / "intrinsics.json", IntrinsicsToJson(r).dump(2) + "\n");
  WriteOrFail(group, out / "intrinsics.html", IntrinsicsReportHtml(r));
  std::printf("wrote %s and %s\n", (out / "intrinsics.json").string().c_str(),
              (out / "intrinsics.html").string().c_str());
}

struct BundleArgs {
  std::string dir, out, intrinsics, model = "paraboloid_nontelecentric";
  std::string strategy = "joint", solver = "auto", loss = "huber", gauge = "priors";
  std::string detections = "live";
  double sigma_px = 0.5, loss_scale = 3.0, planar_weight = 1.0;
  bool no_odometry = false;
  int covariance_frames = 20, max_iterations = 50, rounds = 3;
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
    auto spec = CameraSpecFromJson(f.value("camera_intrinsics", nlohmann::json()), path);
    if (!spec.ok()) Fail(group, kExitCannotOpen, spec.status().ToString());
    return spec.value();
  }
  Fail(group, kExitCannotOpen, path + ": no fit of model " + model);
}

void RunBundle(const BundleArgs& a) {
  const char* group = "bundle";
  BundleOptions o;
  if (!ParseBundleStrategy(a.strategy, &o.strategy)) {
    Fail(group, kExitUsage, "--strategy: expected joint or alternation, got " + a.strategy);
  }
  if (!ParseLinearSolver(a.solver, &o.linear_solver)) {
    Fail(group, kExitUsage,
         "--solver: expected auto, dense_schur, sparse_schur or iterative_schur, got " + a.solver);
  }
  if (!ParseRobustLoss(a.loss, &o.loss)) {
    Fail(group, kExitUsage, "--loss: expected none, huber or cauchy, got " + a.loss);
  }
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
  o.covariance_frames = a.covariance_frames;
  o.max_iterations = a.max_iterations;
  o.alternation_rounds = a.rounds;
  std::string why;
  if (!o.IsValid(&why)) Fail(group, kExitUsage, why);
  CalibrationProblem p = LoadOrFail(group, a.dir, a.sigma_px, a.detections);
  if (!a.intrinsics.empty()) p.camera = IntrinsicsFromFile(group, a.intrinsics, a.model);
  MakeOutDir(group, a.out);
  std::fprintf(stderr, "soi bundle: %zu frames, %zu fiducials, %zu corners, camera %s\n",
               p.frames.size(), p.fiducials.size(), p.observations.size(), p.camera.model.c_str());
  const int64_t steps =
      o.strategy == BundleStrategy::kJoint ? o.max_iterations : 2 * o.alternation_rounds;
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

}  // namespace

void RegisterCalibrationCommands(CLI::App& app) {
  CLI::App* cal = app.add_subcommand("calibrate", "Calibrate the camera from a capture dataset");
  cal->require_subcommand(1);
  auto ia = std::make_shared<IntrinsicsArgs>();
  CLI::App* intr = cal->add_subcommand(
      "intrinsics",
      "Fit the ideal, non-telecentric and Mei models with the poses to the fiducial corners");
  intr->add_option("dir", ia->dir, "Dataset directory")->required();
  intr->add_option("--out", ia->out, "Output directory (intrinsics.json, intrinsics.html)")
      ->required();
  intr->add_option("--models", ia->models, "Models to fit")->delimiter(',');
  intr->add_option("--sigma-px", ia->sigma_px, "Corner detection sigma, pixels")
      ->check(CLI::PositiveNumber);
  intr->add_option("--planar-weight", ia->planar_weight,
                   "Weight of the planar-motion prior on the poses (0: off)");
  intr->add_option("--max-iterations", ia->max_iterations, "Solver iterations per model")
      ->check(CLI::PositiveNumber);
  intr->add_option("--detections", ia->detections,
                   "live (the records'), offline (`soi track`'s file in the dataset) or a file");
  intr->callback([ia] { RunIntrinsics(*ia); });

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
  bundle->add_option("--covariance-frames", ba->covariance_frames,
                     "Frames whose marginal covariance is computed (-1: all, 0: none)");
  bundle->add_option("--max-iterations", ba->max_iterations, "Joint solver iterations");
  bundle->add_option("--rounds", ba->rounds, "Alternation rounds");
  bundle->add_option("--detections", ba->detections,
                     "live (the records'), offline (`soi track`'s file in the dataset) or a file");
  bundle->callback([ba] { RunBundle(*ba); });
}

}  // namespace soi::cli
