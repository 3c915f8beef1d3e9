// View-dependent geometry modification (soi/host/vdgm/depth_modification.hpp): the discrete
// Poisson equation of ar-vdgm-vdtm Eq. (1)-(2) on depth maps of known shape. The optimality
// condition is checked with this file's own reading of the equation, not the library's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "vdgm_depth_maps.hpp"

namespace soi::vdgm {
namespace {

using testing::At;
using testing::Sphere;

// The paper's Omega_E: Omega_U dilated (3 x 3) `expand` times.
std::vector<std::uint8_t> Expanded(const DepthMap& d, int expand) {
  std::vector<std::uint8_t> r(d.depth.size());
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) r[static_cast<std::size_t>(y * d.width + x)] = d.Has(x, y);
  for (int it = 0; it < expand; ++it) {
    std::vector<std::uint8_t> n = r;
    for (int y = 0; y < d.height; ++y)
      for (int x = 0; x < d.width; ++x)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx >= 0 && yy >= 0 && xx < d.width && yy < d.height &&
                r[static_cast<std::size_t>(yy * d.width + xx)])
              n[static_cast<std::size_t>(y * d.width + x)] = 1;
          }
    r.swap(n);
  }
  return r;
}

// max_j |dE/dd_j| / max |dbar| for E of Eq. (1), over the pixels the solve filled.
double Stationarity(const DepthMap& in, const DepthMap& out, const ModifyOptions& o) {
  const std::vector<std::uint8_t> region = Expanded(in, o.expand_px);
  double worst = 0, scale = 0;
  for (float v : in.depth) scale = std::max(scale, static_cast<double>(v));
  for (int y = 0; y < in.height; ++y) {
    for (int x = 0; x < in.width; ++x) {
      if (!out.Has(x, y)) continue;
      double g = in.Has(x, y) ? At(out, x, y) - At(in, x, y) : 0.0;
      const int nx[4] = {x + 1, x - 1, x, x}, ny[4] = {y, y, y + 1, y - 1};
      for (int k = 0; k < 4; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= in.width || ny[k] >= in.height) continue;
        if (!region[static_cast<std::size_t>(ny[k] * in.width + nx[k])]) continue;
        if (in.Has(x, y) && in.Has(nx[k], ny[k]) &&
            std::abs(At(in, x, y) - At(in, nx[k], ny[k])) > o.jump_edge)
          continue;
        g += o.smoothness * (At(out, x, y) - At(out, nx[k], ny[k]));
      }
      worst = std::max(worst, std::abs(g));
    }
  }
  return worst / scale;
}

TEST(VdgmDepth, EverySolverReachesTheMinimumOfEquationOne) {
  const DepthMap in = Sphere(160, 120, 80, 60, 45, 1.0, 0.002, 6, 0.002, 3);
  DepthMap ref;
  for (Solver s :
       {Solver::kCg, Solver::kJacobiCg, Solver::kIcCg, Solver::kMultigridCg, Solver::kEigenCg}) {
    ModifyOptions o;
    o.solver = s;
    o.tolerance = 1e-10;
    o.expand_px = 5;
    o.jump_edge = 0.01;
    o.warm_start = false;
    DepthModifier m;
    DepthMap out;
    ModifyStats st;
    ASSERT_TRUE(m.Modify(in, o, &out, &st).ok());
    EXPECT_TRUE(st.converged) << SolverName(s) << " " << st.relative_residual;
    const double g = Stationarity(in, out, o);
    std::printf("%-9s %4d iterations, residual %.1e, stationarity %.1e, %d unknowns (%d ring)\n",
                SolverName(s), st.iterations, st.relative_residual, g, st.unknowns,
                st.expanded_pixels);
    EXPECT_LT(g, 2e-6) << SolverName(s);  // the output is float: ~1e-7 per neighbour
    if (ref.depth.empty()) {
      ref = out;
      continue;
    }
    double diff = 0;
    for (std::size_t i = 0; i < out.depth.size(); ++i)
      diff = std::max(diff, static_cast<double>(std::abs(out.depth[i] - ref.depth[i])));
    EXPECT_LT(diff, 1e-5) << SolverName(s);
  }
}

TEST(VdgmDepth, ExpansionCoversTheChippedSilhouetteAtPlausibleDepths) {
  const DepthMap truth = Sphere(200, 200, 100, 100, 70, 1.0, 0.002);
  const DepthMap rough = Sphere(200, 200, 100, 100, 70, 1.0, 0.002, 8, 0.0, 5);
  ModifyOptions o;
  o.expand_px = 8;
  o.jump_edge = 0.02;
  DepthModifier m;
  DepthMap out;
  ModifyStats st;
  ASSERT_TRUE(m.Modify(rough, o, &out, &st).ok());
  ASSERT_TRUE(st.converged);
  int missing = 0, regained = 0;
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 200; ++x) {
      if (!truth.Has(x, y) || rough.Has(x, y)) continue;
      ++missing;
      if (!out.Has(x, y)) continue;
      ++regained;
      // Between the sphere's nearest point and its silhouette depth.
      EXPECT_GE(At(out, x, y), 1.0 - 1e-3);
      EXPECT_LE(At(out, x, y), 1.0 + 0.14 + 1e-3);
    }
  }
  std::printf("chipped: %d pixels missing, %d regained by the expansion (%d ring pixels)\n",
              missing, regained, st.expanded_pixels);
  ASSERT_GT(missing, 100);
  EXPECT_EQ(regained, missing);  // bites up to 8 px deep, expansion 8 px
  EXPECT_EQ(st.data_pixels + st.expanded_pixels, st.unknowns);
  // No expansion: the region stays the mesh's.
  o.expand_px = 0;
  ASSERT_TRUE(m.Modify(rough, o, &out, &st).ok());
  EXPECT_EQ(st.expanded_pixels, 0);
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) EXPECT_EQ(out.Has(x, y), rough.Has(x, y));
}

TEST(VdgmDepth, JumpEdgesStaySharpAndSmoothSurfacesAreSmoothed) {
  // A plane at 1 m with 2 mm noise on the left, a step to 1.5 m on the right (a self-occlusion).
  DepthMap in = testing::Empty(80, 60);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0, 1);
  for (int y = 10; y < 50; ++y)
    for (int x = 10; x < 70; ++x)
      At(in, x, y) = static_cast<float>((x < 40 ? 1.0 : 1.5) + 0.002 * n01(rng));
  ModifyOptions o;
  o.expand_px = 2;
  o.jump_edge = 0.1;
  DepthModifier m;
  DepthMap out;
  ModifyStats st;
  ASSERT_TRUE(m.Modify(in, o, &out, &st).ok());
  double step = 1e9;
  for (int y = 12; y < 48; ++y)
    step = std::min(step, static_cast<double>(At(out, 40, y) - At(out, 39, y)));
  EXPECT_GT(step, 0.47);             // 0.5 less the smoothed 2 mm noise on both sides
  EXPECT_EQ(st.jump_pairs_cut, 40);  // one per row of the step
  // Smoothing: the noise inside the left plane drops.
  auto noise = [&](const DepthMap& d) {
    double s = 0;
    int n = 0;
    for (int y = 15; y < 45; ++y)
      for (int x = 15; x < 35; ++x, ++n) s += std::pow(At(d, x, y) - 1.0, 2);
    return std::sqrt(s / n);
  };
  EXPECT_LT(noise(out), 0.6 * noise(in));
  // theta_JE at infinity: the step is smoothed across (the artifact of a plain low-pass filter).
  o.jump_edge = std::numeric_limits<double>::infinity();
  ASSERT_TRUE(m.Modify(in, o, &out, &st).ok());
  double smoothed = 0;
  for (int y = 12; y < 48; ++y)
    smoothed = std::max(smoothed, static_cast<double>(At(out, 40, y) - At(out, 39, y)));
  EXPECT_LT(smoothed, 0.4);
  EXPECT_EQ(st.jump_pairs_cut, 0);
}

TEST(VdgmDepth, WarmStartFromThePreviousFrameTakesFewerIterations) {
  for (Solver s : {Solver::kJacobiCg, Solver::kMultigridCg}) {
    ModifyOptions o;
    o.solver = s;
    DepthModifier m;
    DepthMap out;
    ModifyStats first, cold, warm;
    ASSERT_TRUE(
        m.Modify(Sphere(256, 256, 128, 128, 90, 1.0, 0.002, 6, 0.001, 1), o, &out, &first).ok());
    const DepthMap next = Sphere(256, 256, 129, 128, 90, 1.0, 0.002, 6, 0.001, 1);  // 1 px on
    ASSERT_TRUE(m.Modify(next, o, &out, &warm).ok());
    DepthModifier fresh;
    ASSERT_TRUE(fresh.Modify(next, o, &out, &cold).ok());
    std::printf("%s: cold %d iterations (%.2f ms), warm %d (%.2f ms)\n", SolverName(s),
                cold.iterations, cold.solve_ms, warm.iterations, warm.solve_ms);
    EXPECT_TRUE(warm.warm_started);
    EXPECT_FALSE(cold.warm_started);
    EXPECT_TRUE(warm.converged && cold.converged);
    EXPECT_LT(warm.iterations, cold.iterations) << SolverName(s);
  }
}

TEST(VdgmDepth, MultigridNeedsFarFewerIterationsThanJacobi) {
  const DepthMap in = Sphere(512, 512, 256, 256, 230, 1.0, 0.001, 10, 0.001, 2);
  ModifyOptions o;
  o.warm_start = false;
  int iters[2], unknowns = 0;
  for (int i = 0; i < 2; ++i) {
    o.solver = i == 0 ? Solver::kJacobiCg : Solver::kMultigridCg;
    DepthModifier m;
    DepthMap out;
    ModifyStats st;
    ASSERT_TRUE(m.Modify(in, o, &out, &st).ok());
    ASSERT_TRUE(st.converged);
    iters[i] = st.iterations;
    unknowns = st.unknowns;
  }
  std::printf("%d unknowns: jacobi %d iterations, multigrid %d\n", unknowns, iters[0], iters[1]);
  EXPECT_LT(iters[1] * 4, iters[0]);
}

TEST(VdgmDepth, BadInputIsRefusedByName) {
  DepthModifier m;
  DepthMap out;
  ModifyStats st;
  const DepthMap in = Sphere(32, 32, 16, 16, 10);
  ModifyOptions o;
  o.expand_px = -1;
  EXPECT_NE(m.Modify(in, o, &out, &st).message().find("expand_px"), std::string::npos);
  o = {};
  o.smoothness = 0;
  EXPECT_NE(m.Modify(in, o, &out, &st).message().find("smoothness"), std::string::npos);
  o = {};
  o.tolerance = 0;
  EXPECT_NE(m.Modify(in, o, &out, &st).message().find("tolerance"), std::string::npos);
  o = {};
  const std::vector<std::uint8_t> wrong(10, 1);
  const Status s = m.Modify(in, o, &out, &st, &wrong);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("target region: 10 values, expected 1024"), std::string::npos)
      << s.message();
  DepthMap bad = in;
  bad.depth.pop_back();
  EXPECT_NE(m.Modify(bad, o, &out, &st).message().find("32x32 with 1023"), std::string::npos);
  EXPECT_EQ(ParseSolver("multigrid").value(), Solver::kMultigridCg);
  EXPECT_NE(ParseSolver("gauss").status().message().find("expected cg, jacobi"), std::string::npos);
}

}  // namespace
}  // namespace soi::vdgm
