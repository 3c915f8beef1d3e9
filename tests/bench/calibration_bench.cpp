// Bundle adjustment benchmarks on synthetic runs with ground truth (no rendering: corners are
// projected through the true non-telecentric camera, 0.5 px noise, 1 % of the detections
// outliers moved 5-40 px, tape-measured fiducial priors off by up to 10 cm, live-pose starts
// 5 cm / 1.1 deg off, odometry with 1 % drift). The bundle solves with the camera a calibration
// gives (`CalibrateIntrinsics` on a calibration run of its own, 60 positions, the tags under
// their priors), as a real host would; `oracle/joint` beside it solves with the true camera and
// no outliers, to say what they cost:
//  1. `gallery`, SOI_CALIBRATION_BENCH_FRAMES frames (default 2000): the joint solve with each
//     linear solver and the alternation run to its stopping rule, with its cost and error after
//     every round; pose RMS (mm, deg) and fiducial RMS (mm) against truth, absolute and after
//     the best rigid alignment of the fiducials, against run time; time ratios against the
//     DENSE_SCHUR joint solve in the same process;
//  2. the marginal covariance of 20 poses on the same problem;
//  3. a SOI_CALIBRATION_BENCH_BIG_FRAMES-frame run (default 15000) solved with the solver the
//     size selects (goal: at most 60 s on 2 cores).
// Writes calibration_bench.csv, calibration_bench.json and calibration_bench.html (error
// against time) next to --benchmark_out (or in the working directory).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench_out_dir.hpp"
#include "calibration_synthetic.hpp"
#include "soi/common/camera/camera_compare.hpp"
#include "soi/host/calibration/bundle.hpp"
#include "soi/host/calibration/intrinsics.hpp"
#include "soi/host/calibration/report.hpp"

namespace {

using namespace soi;
using namespace soi::calib;

int EnvInt(const char* name, int fallback) {
  const char* e = std::getenv(name);
  return e != nullptr && std::atoi(e) > 0 ? std::atoi(e) : fallback;
}

// A synthetic gallery walk of the true non-telecentric camera, 0.5 px noise.
testing::SyntheticOptions GalleryWalk(int frames, double line_spacing_m, double step_m) {
  testing::SyntheticOptions o;
  o.scene_file = std::string(SOI_SCENES_DIR) + "/gallery.yaml";
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.frames = frames;
  o.line_spacing_m = line_spacing_m;
  o.step_m = step_m;
  o.pixel_sigma = 0.5;
  return o;
}

// The camera a calibration run gives: 60 positions of their own (another seed), the nominal
// ideal paraboloid to start from, the non-telecentric fit with the tags under their priors.
const camera::CameraSpec& CalibratedCamera() {
  static const camera::CameraSpec spec = [] {
    testing::SyntheticOptions o = GalleryWalk(60, 1.0, 0.5);
    o.start_camera = camera::NominalParaboloidSpec(o.true_camera.width, o.true_camera.height);
    o.prior_error_max_m = 0.02;
    o.prior_sigma_position_m = 0.01;
    o.seed = 7;
    auto d = testing::MakeSynthetic(o);
    if (!d.ok()) {
      std::fprintf(stderr, "%s\n", d.status().ToString().c_str());
      std::exit(1);
    }
    IntrinsicsOptions io;
    io.models = {"paraboloid", "paraboloid_nontelecentric"};
    io.compute_covariance = false;
    const IntrinsicsResult r = CalibrateIntrinsics(d->problem, io);
    const ModelFit* nt = r.Find("paraboloid_nontelecentric");
    if (nt == nullptr || !nt->converged) {
      std::fprintf(stderr, "the calibration run did not converge\n");
      std::exit(1);
    }
    const auto err = camera::CompareCameras(nt->spec, o.true_camera);
    std::fprintf(stderr, "calibrated camera: %.3f px RMS, %.3f px RMS from the true camera\n",
                 nt->rms_px, err.ok() ? err->rms_px : -1.0);
    return nt->spec;
  }();
  return spec;
}

// `oracle`: the true camera and no outliers (the ablation); else the calibrated camera and 1 %
// outlier detections.
const testing::SyntheticData& Run(int frames, bool oracle = false) {
  static std::map<std::pair<int, bool>, std::unique_ptr<testing::SyntheticData>> cache;
  auto& slot = cache[{frames, oracle}];
  if (!slot) {
    testing::SyntheticOptions o = GalleryWalk(frames, 0.4, 0.1);
    if (!oracle) o.start_camera = CalibratedCamera();
    o.outlier_fraction = oracle ? 0.0 : 0.01;
    o.prior_error_max_m = 0.10;
    o.seed = 2026;
    auto d = testing::MakeSynthetic(o);
    if (!d.ok()) {
      std::fprintf(stderr, "%s\n", d.status().ToString().c_str());
      std::exit(1);
    }
    slot = std::make_unique<testing::SyntheticData>(std::move(d).value());
  }
  return *slot;
}

struct Figure {
  std::string name;
  int frames = 0;
  double time_s = 0, covariance_s = 0;
  double rms_px = 0;
  testing::Errors absolute, aligned;
  int iterations = 0;
  std::string solver;
  bool converged = false;
};
std::vector<Figure> g_figures;

void Record(const std::string& name, const testing::SyntheticData& d, const BundleResult& r,
            benchmark::State& state) {
  Figure f;
  f.name = name;
  f.frames = static_cast<int>(d.problem.frames.size());
  f.time_s = r.summary.time_s;
  f.covariance_s = r.summary.covariance_time_s;
  f.rms_px = r.summary.rms_px;
  f.absolute = testing::Compare(r.poses, r.fiducials, d.true_poses, d.true_tags, false);
  f.aligned = testing::Compare(r.poses, r.fiducials, d.true_poses, d.true_tags, true);
  f.iterations = r.summary.iterations;
  f.solver = r.summary.linear_solver;
  f.converged = r.summary.converged;
  state.counters["pose_mm"] = f.absolute.position_rms_m * 1e3;
  state.counters["pose_deg"] = f.absolute.rotation_rms_deg;
  state.counters["fid_mm"] = f.absolute.fiducial_rms_m * 1e3;
  state.counters["aligned_pose_mm"] = f.aligned.position_rms_m * 1e3;
  state.counters["aligned_fid_mm"] = f.aligned.fiducial_rms_m * 1e3;
  state.counters["rms_px"] = f.rms_px;
  state.counters["iterations"] = f.iterations;
  g_figures.push_back(f);
}

void BM_GalleryJoint(benchmark::State& state) {
  const testing::SyntheticData& d = Run(EnvInt("SOI_CALIBRATION_BENCH_FRAMES", 2000));
  BundleOptions o;
  o.linear_solver = static_cast<LinearSolver>(state.range(0));
  o.covariance_frames = 0;
  BundleResult r;
  for (auto _ : state) r = BundleAdjust(d.problem, o);
  Record(std::string("joint/") + LinearSolverName(o.linear_solver), d, r, state);
}
BENCHMARK(BM_GalleryJoint)
    ->Arg(static_cast<int>(LinearSolver::kDenseSchur))
    ->Arg(static_cast<int>(LinearSolver::kSparseSchur))
    ->Arg(static_cast<int>(LinearSolver::kIterativeSchur))
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

// The ablation: the same walk with the true camera and no outliers (an oracle no host has).
void BM_GalleryJointOracle(benchmark::State& state) {
  const testing::SyntheticData& d = Run(EnvInt("SOI_CALIBRATION_BENCH_FRAMES", 2000), true);
  BundleOptions o;
  o.covariance_frames = 0;
  BundleResult r;
  for (auto _ : state) r = BundleAdjust(d.problem, o);
  Record("oracle/joint (true camera, no outliers)", d, r, state);
}
BENCHMARK(BM_GalleryJointOracle)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// One row per outer round of the alternation: error against truth as it runs.
struct RoundFigure {
  AlternationRound round;
  testing::Errors absolute, aligned;
};
std::vector<RoundFigure> g_rounds;

// The alternation run to convergence (its own stopping rule, at most 60 rounds), the error
// against truth recorded after every round.
void BM_GalleryAlternation(benchmark::State& state) {
  const testing::SyntheticData& d = Run(EnvInt("SOI_CALIBRATION_BENCH_FRAMES", 2000));
  BundleOptions o;
  o.strategy = BundleStrategy::kAlternation;
  o.alternation_rounds = 60;
  o.covariance_frames = 0;
  o.on_round = [&](const AlternationRound& r, const std::vector<SE3d>& poses,
                   const std::vector<SE3d>& tags) {
    g_rounds.push_back({r, testing::Compare(poses, tags, d.true_poses, d.true_tags, false),
                        testing::Compare(poses, tags, d.true_poses, d.true_tags, true)});
  };
  BundleResult r;
  for (auto _ : state) {
    g_rounds.clear();
    r = BundleAdjust(d.problem, o);
  }
  Record("alternation", d, r, state);
  state.counters["rounds"] = static_cast<double>(r.summary.rounds.size()) - 1;
  state.counters["fiducial_step_frames"] = r.summary.fiducial_step_frames;
  std::printf("%s\n", r.summary.message.c_str());
}
BENCHMARK(BM_GalleryAlternation)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_GalleryCovariance(benchmark::State& state) {
  const testing::SyntheticData& d = Run(EnvInt("SOI_CALIBRATION_BENCH_FRAMES", 2000));
  BundleOptions o;
  o.covariance_frames = 20;
  BundleResult r;
  for (auto _ : state) r = BundleAdjust(d.problem, o);
  Record("joint/auto+covariance", d, r, state);
  state.counters["covariance_s"] = r.summary.covariance_time_s;
  state.counters["covariance_ok"] = r.summary.covariance_ok;
}
BENCHMARK(BM_GalleryCovariance)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_Large(benchmark::State& state) {
  const testing::SyntheticData& d = Run(EnvInt("SOI_CALIBRATION_BENCH_BIG_FRAMES", 15000));
  BundleOptions o;
  o.covariance_frames = 0;
  BundleResult r;
  for (auto _ : state) r = BundleAdjust(d.problem, o);
  Record("large/auto", d, r, state);
}
BENCHMARK(BM_Large)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

std::string ErrorTimeSvg() {
  double tmax = 1e-3, emax = 1e-3;
  for (const Figure& f : g_figures) {
    if (f.name.rfind("large", 0) == 0) continue;
    tmax = std::max(tmax, f.time_s * 1.15);
    emax = std::max(emax, f.absolute.position_rms_m * 1e3 * 1.2);
  }
  const double W = 640, H = 420, L = 70, B = 60, T = 30, R = 30;
  auto X = [&](double v) { return L + v / tmax * (W - L - R); };
  auto Y = [&](double v) { return H - B - v / emax * (H - B - T); };
  std::string s =
      "<svg xmlns='http://www.w3.org/2000/svg' width='640' height='420' "
      "font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' "
      "fill='white'/>\n<text x='70' y='18' font-size='13'>gallery bundle adjustment: "
      "pose RMS error against run time</text>\n";
  s += "<line x1='70' y1='360' x2='610' y2='360' stroke='black'/><line x1='70' y1='30' x2='70' "
       "y2='360' stroke='black'/>\n";
  for (int i = 0; i <= 5; ++i) {
    char buf[256];
    std::snprintf(
        buf, sizeof buf, "<text x='%.0f' y='%.0f'>%.1f</text><text x='%.0f' y='%.0f'>%.1f</text>\n",
        X(tmax * i / 5) - 10, H - B + 16, tmax * i / 5, L - 40, Y(emax * i / 5) + 4, emax * i / 5);
    s += buf;
  }
  s += "<text x='260' y='405'>run time (s)</text><text x='15' y='210' transform='rotate(-90 15 "
       "210)'>pose RMS (mm)</text>\n";
  // The alternation's rounds: its error against time as it runs (round 0 off the top is cut).
  if (!g_rounds.empty()) {
    s += "<polyline fill='none' stroke='darkorange' stroke-dasharray='4 3' points='";
    for (const RoundFigure& r : g_rounds) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", X(r.round.time_s),
                    Y(std::min(r.absolute.position_rms_m * 1e3, emax)));
      s += buf;
    }
    s += "'/>\n";
  }
  for (const Figure& f : g_figures) {
    if (f.name.rfind("large", 0) == 0) continue;
    const bool joint = f.name.rfind("joint", 0) == 0;
    char buf[512];
    std::snprintf(
        buf, sizeof buf,
        "<circle cx='%.1f' cy='%.1f' r='4' fill='%s'/><text x='%.1f' y='%.1f'>%s</text>\n",
        X(f.time_s), Y(f.absolute.position_rms_m * 1e3), joint ? "steelblue" : "darkorange",
        X(f.time_s) + 6, Y(f.absolute.position_rms_m * 1e3) - 6, f.name.c_str());
    s += buf;
  }
  return s + "</svg>\n";
}

std::string RoundsTable() {
  if (g_rounds.empty()) return "";
  std::string t =
      "<h2>Alternation, per round</h2>\n<table><tr><th>round</th><th>time s</th><th>joint "
      "cost</th><th>largest camera move mm</th><th>pose mm</th><th>pose deg</th><th>fiducial "
      "mm</th><th>aligned pose mm</th><th>aligned fiducial mm</th></tr>\n";
  for (const RoundFigure& f : g_rounds) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "<tr><td>%d</td><td>%.2f</td><td>%.6g</td><td>%.3f</td><td>%.2f</td><td>%.4f</td>"
                  "<td>%.2f</td><td>%.2f</td><td>%.2f</td></tr>\n",
                  f.round.round, f.round.time_s, f.round.cost, f.round.max_pose_change_m * 1e3,
                  f.absolute.position_rms_m * 1e3, f.absolute.rotation_rms_deg,
                  f.absolute.fiducial_rms_m * 1e3, f.aligned.position_rms_m * 1e3,
                  f.aligned.fiducial_rms_m * 1e3);
    t += buf;
  }
  return t + "</table>\n";
}

void WriteFigures(const std::filesystem::path& dir) {
  std::string csv =
      "name,frames,solver,time_s,covariance_s,iterations,converged,rms_px,pose_mm,pose_deg,"
      "fiducial_mm,aligned_pose_mm,aligned_pose_deg,aligned_fiducial_mm\n";
  nlohmann::json js = nlohmann::json::array();
  std::string rows;
  for (const Figure& f : g_figures) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "%s,%d,%s,%.3f,%.3f,%d,%d,%.4f,%.3f,%.4f,%.3f,%.3f,%.4f,%.3f\n",
                  f.name.c_str(), f.frames, f.solver.c_str(), f.time_s, f.covariance_s,
                  f.iterations, f.converged ? 1 : 0, f.rms_px, f.absolute.position_rms_m * 1e3,
                  f.absolute.rotation_rms_deg, f.absolute.fiducial_rms_m * 1e3,
                  f.aligned.position_rms_m * 1e3, f.aligned.rotation_rms_deg,
                  f.aligned.fiducial_rms_m * 1e3);
    csv += buf;
    std::snprintf(buf, sizeof buf,
                  "<tr><td>%s</td><td>%d</td><td>%s</td><td>%.2f</td><td>%d</td><td>%.3f</td><td>"
                  "%.2f</td><td>%.3f</td><td>%.2f</td><td>%.2f</td></tr>\n",
                  f.name.c_str(), f.frames, f.solver.c_str(), f.time_s, f.iterations, f.rms_px,
                  f.absolute.position_rms_m * 1e3, f.absolute.rotation_rms_deg,
                  f.absolute.fiducial_rms_m * 1e3, f.aligned.position_rms_m * 1e3);
    rows += buf;
    js.push_back({{"name", f.name},
                  {"frames", f.frames},
                  {"solver", f.solver},
                  {"time_s", f.time_s},
                  {"covariance_s", f.covariance_s},
                  {"iterations", f.iterations},
                  {"rms_px", f.rms_px},
                  {"pose_rms_m", f.absolute.position_rms_m},
                  {"pose_rms_deg", f.absolute.rotation_rms_deg},
                  {"fiducial_rms_m", f.absolute.fiducial_rms_m},
                  {"aligned_pose_rms_m", f.aligned.position_rms_m},
                  {"aligned_fiducial_rms_m", f.aligned.fiducial_rms_m}});
  }
  const std::string html =
      "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>calibration bench</title>"
      "<style>td,th{border:1px solid #ccc;padding:2px 8px}</style></head><body>\n<h1>Bundle "
      "adjustment on synthetic gallery runs</h1>\n<table><tr><th>run</th><th>frames</th><th>"
      "solver</th><th>time s</th><th>iterations</th><th>RMS px</th><th>pose mm</th><th>pose "
      "deg</th><th>fiducial mm</th><th>aligned pose mm</th></tr>\n" +
      rows + "</table>\n" + ErrorTimeSvg() + RoundsTable() + "</body></html>\n";
  for (const auto& [name, text] :
       std::vector<std::pair<std::string, std::string>>{{"calibration_bench.csv", csv},
                                                        {"calibration_bench.json", js.dump(2)},
                                                        {"calibration_bench.html", html}}) {
    const Status s = report::WriteTextFile(dir / name, text);
    if (!s.ok()) std::fprintf(stderr, "%s\n", s.ToString().c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path out = soi::bench::BenchOutDir(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (g_figures.empty()) return 0;
  double base = 0;
  for (const Figure& f : g_figures) {
    if (f.name == "joint/dense_schur") base = f.time_s;
  }
  std::printf(
      "\nBundle adjustment against truth (goals on gallery: pose <= 10 mm and 0.2 deg, "
      "fiducials <= 10 mm; large run <= 60 s):\n");
  for (const Figure& f : g_figures) {
    std::printf(
        "  %-24s %6d frames %-20s %7.2f s%s  %3d it  RMS %.3f px  pose %6.2f mm %.4f deg  "
        "fid %6.2f mm  (aligned: pose %6.2f mm, fid %6.2f mm)",
        f.name.c_str(), f.frames, f.solver.c_str(), f.time_s,
        base > 0 ? (" (" + std::to_string(f.time_s / base).substr(0, 5) + "x)").c_str() : "",
        f.iterations, f.rms_px, f.absolute.position_rms_m * 1e3, f.absolute.rotation_rms_deg,
        f.absolute.fiducial_rms_m * 1e3, f.aligned.position_rms_m * 1e3,
        f.aligned.fiducial_rms_m * 1e3);
    if (f.covariance_s > 0) std::printf("  covariance %.2f s", f.covariance_s);
    std::printf("\n");
  }
  if (!g_rounds.empty()) {
    std::printf(
        "\nAlternation per round (round 0: the first pose step; the joint cost, the largest "
        "camera move in the round, error against truth):\n");
    for (const RoundFigure& f : g_rounds) {
      std::printf(
          "  round %2d  %7.2f s  cost %12.6g  moved %8.3f mm  pose %6.2f mm "
          "%.4f deg  fid %6.2f mm  (aligned: pose %6.2f mm, fid %6.2f mm)\n",
          f.round.round, f.round.time_s, f.round.cost, f.round.max_pose_change_m * 1e3,
          f.absolute.position_rms_m * 1e3, f.absolute.rotation_rms_deg,
          f.absolute.fiducial_rms_m * 1e3, f.aligned.position_rms_m * 1e3,
          f.aligned.fiducial_rms_m * 1e3);
    }
  }
  WriteFigures(out);
  std::printf("figures: %s\n", (out / "calibration_bench.html").string().c_str());
  return 0;
}
