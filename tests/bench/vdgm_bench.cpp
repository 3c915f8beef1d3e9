// VDGM's Poisson solve (soi/host/vdgm/depth_modification.hpp) against run time: every solver's
// relative residual against iterations and milliseconds on a close-up object of ~200k pixels
// (the size), a walk of frames with the camera moving 1 px per frame (warm starts), and
// the time per frame against object pixels. Times are ratios to Eigen's ConjugateGradient (the
// library peer) in the same process. Writes vdgm_residual.svg, vdgm_scaling.svg and
// vdgm_bench.json next to --benchmark_out (or here).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "bench_out_dir.hpp"
#include "soi/host/report/html.hpp"
#include "vdgm_depth_maps.hpp"

namespace {

using namespace soi;
using namespace soi::vdgm;

// Eigen's CG first: the others' times are ratios to it.
const Solver kSolvers[] = {Solver::kEigenCg, Solver::kCg, Solver::kJacobiCg, Solver::kIcCg,
                           Solver::kMultigridCg};
const char* kColours[] = {"#444444", "#c0392b", "#e67e22", "#27ae60", "#2c6fbb"};

// An object of about `pixels` pixels: a chipped, noisy sphere filling a square image to 60 %.
DepthMap Object(int pixels, double shift_px, std::uint64_t seed) {
  const double r = std::sqrt(pixels / M_PI);
  const int side = static_cast<int>(std::ceil(2 * r / 0.8)) + 16;
  return testing::Sphere(side, side, side / 2.0 + shift_px, side / 2.0, r, 1.0, 0.3 / r, 0.04 * r,
                         0.0005, seed);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"VDGM Poisson solve: residual against iterations and time, warm starts, scaling"};
  int pixels = 200000, frames = 10;
  double tolerance = 1e-6;
  app.add_option("--pixels", pixels, "Object pixels of the residual and walk figures");
  app.add_option("--frames", frames, "Frames of the walk (1 px per frame)");
  app.add_option("--tolerance", tolerance, "Relative residual to reach");
  app.allow_extras();
  CLI11_PARSE(app, argc, argv);
  const std::filesystem::path out = bench::BenchOutDir(argc, argv);
  nlohmann::json js;

  // 1. Cold solves: residual against iterations and time.
  const DepthMap obj = Object(pixels, 0, 1);
  std::vector<report::PlotSeries> series;
  double eigen_ms = 0;
  std::printf("object: %dx%d image; cold solve to %.0e relative residual\n", obj.width, obj.height,
              tolerance);
  for (std::size_t i = 0; i < std::size(kSolvers); ++i) {
    ModifyOptions o;
    o.solver = kSolvers[i];
    o.tolerance = tolerance;
    o.warm_start = false;
    o.record_history = true;
    DepthModifier m;
    DepthMap res;
    ModifyStats st;
    if (Status s = m.Modify(obj, o, &res, &st); !s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 1;
    }
    const double total = st.setup_ms + st.solve_ms;
    if (kSolvers[i] == Solver::kEigenCg) eigen_ms = total;
    std::printf(
        "  %-9s %6d unknowns (%d ring)  %5d iterations  residual %.1e  setup %7.1f ms  solve "
        "%8.1f ms  total %8.1f ms (%.2fx Eigen CG)%s\n",
        SolverName(kSolvers[i]), st.unknowns, st.expanded_pixels, st.iterations,
        st.relative_residual, st.setup_ms, st.solve_ms, total, total / std::max(eigen_ms, 1e-9),
        st.converged ? "" : "  NOT converged");
    report::PlotSeries p;
    p.name = SolverName(kSolvers[i]);
    p.colour = kColours[i];
    for (const ResidualSample& h : st.history) {
      p.x.push_back(st.setup_ms + h.time_ms);
      p.y.push_back(std::max(0.0, -std::log10(h.relative_residual)));
    }
    if (p.x.size() == 1) {  // Eigen reports only its end: a line from the start all share
      ModifyOptions zero = o;
      zero.max_iterations = 1;
      zero.tolerance = 0.999;
      DepthModifier z;
      ModifyStats zs;
      DepthMap zr;
      zero.solver = Solver::kCg;
      if (z.Modify(obj, zero, &zr, &zs).ok() && !zs.history.empty()) {
        p.x.insert(p.x.begin(), st.setup_ms);
        p.y.insert(p.y.begin(), std::max(0.0, -std::log10(zs.history.front().relative_residual)));
      }
    }
    series.push_back(p);
    js["cold"][SolverName(kSolvers[i])] = {{"unknowns", st.unknowns},
                                           {"iterations", st.iterations},
                                           {"relative_residual", st.relative_residual},
                                           {"setup_ms", st.setup_ms},
                                           {"solve_ms", st.solve_ms},
                                           {"converged", st.converged}};
  }
  (void)report::WriteTextFile(
      out / "vdgm_residual.svg",
      report::LinePlotSvg(series, "VDGM Poisson solve, " + std::to_string(pixels) + " px object",
                          "time since the frame started, ms (setup included)",
                          "digits of the residual (-log10 |r| / |b|)"));

  // 1b. Error against run time: depth error against the converged solve (1e-10) by tolerance.
  {
    ModifyOptions ref_o;
    ref_o.tolerance = 1e-10;
    ref_o.warm_start = false;
    DepthModifier rm;
    DepthMap ref;
    ModifyStats rst;
    if (!rm.Modify(obj, ref_o, &ref, &rst).ok()) return 1;
    std::printf("error against run time (depth against the 1e-10 solve; depths 1.0-1.3 m)\n");
    for (Solver s : {Solver::kJacobiCg, Solver::kMultigridCg, Solver::kEigenCg}) {
      for (double tol : {1e-2, 1e-3, 1e-4, 1e-5, 1e-6}) {
        ModifyOptions o;
        o.solver = s;
        o.tolerance = tol;
        o.warm_start = false;
        DepthModifier m;
        DepthMap res;
        ModifyStats st;
        if (!m.Modify(obj, o, &res, &st).ok()) return 1;
        double worst = 0, ss = 0;
        for (std::size_t i = 0; i < res.depth.size(); ++i) {
          const double e = std::abs(static_cast<double>(res.depth[i]) - ref.depth[i]);
          worst = std::max(worst, e);
          ss += e * e;
        }
        const double rms = std::sqrt(ss / std::max(st.unknowns, 1));
        std::printf(
            "  %-9s tolerance %.0e: %3d iterations, %6.1f ms, depth error RMS %.3f mm, max %.3f "
            "mm\n",
            SolverName(s), tol, st.iterations, st.setup_ms + st.solve_ms, rms * 1e3, worst * 1e3);
        js["error_vs_time"][SolverName(s)].push_back({{"tolerance", tol},
                                                      {"iterations", st.iterations},
                                                      {"ms", st.setup_ms + st.solve_ms},
                                                      {"rms_mm", rms * 1e3},
                                                      {"max_mm", worst * 1e3}});
      }
    }
  }

  // 2. A walk: the object moves 1 px per frame; warm starts from the previous frame.
  std::printf("walk of %d frames, 1 px per frame (mean per frame after the first)\n", frames);
  for (Solver s : {Solver::kJacobiCg, Solver::kMultigridCg, Solver::kEigenCg}) {
    for (bool warm : {false, true}) {
      ModifyOptions o;
      o.solver = s;
      o.tolerance = tolerance;
      o.warm_start = warm;
      DepthModifier m;
      DepthMap res;
      double ms = 0;
      long long iters = 0;
      for (int f = 0; f < frames; ++f) {
        ModifyStats st;
        if (!m.Modify(Object(pixels, f, 1), o, &res, &st).ok()) return 1;
        if (f == 0) continue;
        ms += st.setup_ms + st.solve_ms;
        iters += st.iterations;
      }
      const double per = ms / std::max(frames - 1, 1);
      std::printf("  %-9s %-5s %6.1f ms/frame  %5.1f iterations/frame\n", SolverName(s),
                  warm ? "warm" : "cold", per,
                  static_cast<double>(iters) / std::max(frames - 1, 1));
      js["walk"][std::string(SolverName(s)) + (warm ? "_warm" : "_cold")] = {
          {"ms_per_frame", per},
          {"iterations_per_frame", static_cast<double>(iters) / std::max(frames - 1, 1)}};
    }
  }

  // 3. Time per frame against object pixels (multigrid, warm, and Eigen's CG).
  std::printf("time per frame against object pixels (warm, 1 px per frame)\n");
  std::vector<report::PlotSeries> scaling(2);
  scaling[0].name = "multigrid, warm";
  scaling[0].colour = kColours[4];
  scaling[1].name = "Eigen CG, warm";
  scaling[1].colour = kColours[0];
  for (int px : {10000, 25000, 50000, 100000, 200000, 400000}) {
    for (int k = 0; k < 2; ++k) {
      ModifyOptions o;
      o.solver = k == 0 ? Solver::kMultigridCg : Solver::kEigenCg;
      o.tolerance = tolerance;
      DepthModifier m;
      DepthMap res;
      ModifyStats st;
      if (!m.Modify(Object(px, 0, 2), o, &res, &st).ok()) return 1;
      double ms = 0;
      for (int f = 1; f <= 3; ++f) {
        if (!m.Modify(Object(px, f, 2), o, &res, &st).ok()) return 1;
        ms += st.setup_ms + st.solve_ms;
      }
      scaling[static_cast<std::size_t>(k)].x.push_back(px / 1000.0);
      scaling[static_cast<std::size_t>(k)].y.push_back(ms / 3);
      std::printf("  %7d px  %-9s %7.1f ms/frame\n", px, SolverName(o.solver), ms / 3);
      js["scaling"][SolverName(o.solver)].push_back({{"pixels", px}, {"ms_per_frame", ms / 3}});
    }
  }
  (void)report::WriteTextFile(out / "vdgm_scaling.svg",
                              report::LinePlotSvg(scaling, "VDGM time per frame, 2 cores",
                                                  "object pixels, thousands", "ms per frame"));
  (void)report::WriteTextFile(out / "vdgm_bench.json", js.dump(2) + "\n");
  std::printf("wrote %s, %s and %s\n", (out / "vdgm_residual.svg").string().c_str(),
              (out / "vdgm_scaling.svg").string().c_str(),
              (out / "vdgm_bench.json").string().c_str());
  return 0;
}
