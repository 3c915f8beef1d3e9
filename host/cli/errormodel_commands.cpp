// `soi error-model DATASET --out DIR [--poses bundle.json] [--intrinsics intrinsics.json
// [--model NAME]] [--pixel-bound PX] [--fiducial-bound M] [--truth TRUTH.csv] [--step N]`: the
// per-image pose error bound of every frame with a pose (host/errormodel/controller.hpp,
// docs/error-model.md), written as DIR/error_model.json, DIR/error_model.svg and
// DIR/error_model.html; with a truth log, the true error beside each bound.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "soi/host/errormodel/controller.hpp"
#include "truth_log.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "error-model";  // Fail's prefix: "soi error-model: ..."

struct Args {
  errormodel::ErrorModelRunOptions o;
  std::string truth, method = "region";
  double pixel_bound = 1.0, fiducial_bound = 0.01;
};

void Run(Args& a) {
  const Result<errormodel::BoundMethod> method = errormodel::ParseBoundMethod(a.method);
  if (!method.ok()) Fail(kCommand, kExitUsage, "--method: " + method.status().message());
  a.o.method = *method;
  std::vector<TruthSample> truth;
  if (!a.truth.empty()) {
    auto t = ReadTruthLog(a.truth);
    if (!t.ok())
      Fail(kCommand, t.status().code() == StatusCode::kIoError ? kExitCannotOpen : kExitCorrupt,
           t.status().message());
    truth = std::move(*t);
    a.o.true_position = [&truth](double t_s) {
      const TruthSample s = TruthAt(truth, t_s);
      return errormodel::Vec2d(s.x, s.y);
    };
  }
  a.o.log = [](std::string_view line) {
    std::fprintf(stderr, "soi %s: %.*s\n", kCommand, static_cast<int>(line.size()), line.data());
  };
  auto s = errormodel::RunErrorModel(a.o);
  if (!s.ok()) Fail(kCommand, ExitCodeFor(s.status()), s.status().ToString());
  std::printf(
      "error model (%s, %.3f s): %zu frames, %zu bounded; bound median %.1f mm (%.5f of the "
      "%.1f m diagonal), p95 %.1f mm, min %.1f mm, max %.1f mm\n",
      s->method.c_str(), s->bound_time_s, s->frames, s->bounded, s->bound_median_m * 1e3,
      s->bound_median_m / s->diagonal_m, s->diagonal_m, s->bound_p95_m * 1e3, s->bound_min_m * 1e3,
      s->bound_max_m * 1e3);
  if (s->with_truth > 0)
    std::printf(
        "  against the truth: true error within the bound in %.2f %% of %zu frames; "
        "median bound / true error %.2f\n",
        100.0 * s->true_error_within_bound, s->with_truth, s->bound_over_true_error_median);
  std::printf("wrote %s, %s and %s\n", s->json_path.c_str(), s->svg_path.c_str(),
              s->html_path.c_str());
}

}  // namespace

void RegisterErrorModelCommands(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand("error-model",
                                   "Per-image pose error bound from detection and fiducial bounds");
  c->add_option("dataset", a->o.dataset, "Capture dataset directory")->required();
  c->add_option("--out", a->o.out, "Output directory")->required();
  CLI::Option* pb =
      c->add_option("--pixel-bound", a->pixel_bound,
                    "Bound of a detection's error (px; default 1, or with --poses the bundle's "
                    "99.9th percentile corner residual)")
          ->check(CLI::Range(0.0, 100.0));
  CLI::Option* fb =
      c->add_option("--fiducial-bound", a->fiducial_bound,
                    "Bound of a mapped fiducial's distance from its true position (m)")
          ->check(CLI::Range(0.0, 10.0));
  c->add_option("--poses", a->o.poses,
                "bundle.json from `soi bundle`: its poses and fiducials (default: live poses)");
  c->add_option("--intrinsics", a->o.intrinsics,
                "intrinsics.json from `soi calibrate intrinsics` (default: the dataset's camera)");
  c->add_option("--model", a->o.model, "Which fit of --intrinsics to use");
  c->add_option("--truth", a->truth, "soi-sim --truth-log CSV: compare with the true error");
  c->add_option("--method", a->method,
                "region (the feasible region under hard bounds) or covariance (the bundle's "
                "pose covariances: soi bundle --covariance-frames -1; needs --poses)");
  c->add_option("--coverage", a->o.covariance_coverage,
                "covariance: the probability the bound holds for a Gaussian error")
      ->check(CLI::Range(0.5, 0.999999));
  c->add_option("--step", a->o.step, "Every N-th frame")->check(CLI::Range(1, 1000000));
  c->add_option("--threads", a->o.threads, "Worker threads")->check(CLI::Range(1, 256));
  c->callback([a, pb, fb] {
    if (pb->count() > 0) a->o.pixel_bound_px = a->pixel_bound;
    if (fb->count() > 0) a->o.fiducial_bound_m = a->fiducial_bound;
    Run(*a);
  });
}

}  // namespace soi::cli
