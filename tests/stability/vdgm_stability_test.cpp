// VDGM's Poisson system on the stiff and extreme cases the issue lists: one-pixel-thin and
// disconnected regions, regions at the image border, theta_JE at 0 and at infinity, a target
// region with a part no data pixel reaches (a singular block), empty and very large regions,
// depths far from 1.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vdgm_depth_maps.hpp"

namespace soi::vdgm {
namespace {

using testing::At;
using testing::Empty;

struct Solved {
  DepthMap out;
  ModifyStats st;
};

Solved Solve(const DepthMap& in, ModifyOptions o,
             const std::vector<std::uint8_t>* target = nullptr) {
  Solved s;
  DepthModifier m;
  const Status status = m.Modify(in, o, &s.out, &s.st, target);
  EXPECT_TRUE(status.ok()) << status.ToString();
  for (float v : s.out.depth) EXPECT_TRUE(std::isfinite(v));
  return s;
}

const Solver kAll[] = {Solver::kCg, Solver::kJacobiCg, Solver::kIcCg, Solver::kMultigridCg,
                       Solver::kEigenCg};

TEST(VdgmStability, OnePixelThinAndDisconnectedRegions) {
  DepthMap in = Empty(64, 48);
  for (int x = 5; x < 60; ++x) At(in, x, 10) = 2.0f;  // a wire
  for (int y = 30; y < 34; ++y)
    for (int x = 40; x < 44; ++x) At(in, x, y) = 3.0f;  // a speck
  At(in, 10, 40) = 1.0f;                                // a single pixel
  for (Solver s : kAll) {
    ModifyOptions o;
    o.solver = s;
    o.expand_px = 1;
    const Solved r = Solve(in, o);
    EXPECT_TRUE(r.st.converged) << SolverName(s);
    // Each part keeps its own depth: nothing bleeds between disconnected parts.
    EXPECT_NEAR(At(r.out, 30, 10), 2.0, 1e-4) << SolverName(s);
    EXPECT_NEAR(At(r.out, 30, 11), 2.0, 1e-4);  // its ring
    EXPECT_NEAR(At(r.out, 41, 31), 3.0, 1e-4);
    EXPECT_NEAR(At(r.out, 10, 40), 1.0, 1e-4);
    EXPECT_NEAR(At(r.out, 11, 41), 1.0, 1e-4);
  }
}

TEST(VdgmStability, RegionsTouchingTheBorder) {
  DepthMap in = Empty(40, 30);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 12; ++x) At(in, x, y) = 1.0f + 0.01f * y;
  for (Solver s : kAll) {
    ModifyOptions o;
    o.solver = s;
    o.expand_px = 3;
    const Solved r = Solve(in, o);
    EXPECT_TRUE(r.st.converged);
    EXPECT_EQ(r.st.expanded_pixels, 3 * 30);
    EXPECT_TRUE(r.out.Has(0, 0) && r.out.Has(14, 29) && !r.out.Has(15, 0));
  }
}

TEST(VdgmStability, JumpEdgeThresholdAtZeroAndInfinity) {
  const DepthMap in = testing::Sphere(64, 64, 32, 32, 25, 1.0, 0.002, 0, 0.001, 4);
  ModifyOptions o;
  o.expand_px = 2;
  o.jump_edge = 0;  // every pair of unequal data pixels cut: inside, the data stand as they are
  Solved r = Solve(in, o);
  EXPECT_TRUE(r.st.converged);
  double worst = 0;
  for (int y = 1; y < 63; ++y)
    for (int x = 1; x < 63; ++x)
      if (in.Has(x, y) && in.Has(x + 1, y) && in.Has(x - 1, y) && in.Has(x, y + 1) &&
          in.Has(x, y - 1))
        worst = std::max(worst, std::abs(static_cast<double>(At(r.out, x, y) - At(in, x, y))));
  EXPECT_LT(worst, 1e-5);
  EXPECT_GT(r.st.jump_pairs_cut, 1000);
  o.jump_edge = std::numeric_limits<double>::infinity();
  r = Solve(in, o);
  EXPECT_TRUE(r.st.converged);
  EXPECT_EQ(r.st.jump_pairs_cut, 0);
}

TEST(VdgmStability, APartWithoutDataIsLeftOutNotSolved) {
  DepthMap in = Empty(50, 50);
  for (int y = 5; y < 15; ++y)
    for (int x = 5; x < 15; ++x) At(in, x, y) = 1.0f;
  std::vector<std::uint8_t> target(50 * 50, 0);
  for (int y = 30; y < 40; ++y)
    for (int x = 30; x < 40; ++x) target[static_cast<std::size_t>(y * 50 + x)] = 1;
  for (Solver s : kAll) {
    ModifyOptions o;
    o.solver = s;
    const Solved r = Solve(in, o, &target);
    EXPECT_TRUE(r.st.converged) << SolverName(s);
    EXPECT_EQ(r.st.dropped_pixels, 100);
    EXPECT_EQ(r.st.unknowns, 100);
    EXPECT_FALSE(r.out.Has(35, 35));
    EXPECT_NEAR(At(r.out, 10, 10), 1.0, 1e-5);
  }
  // Nothing but a target: every pixel dropped, no solve.
  const Solved none = Solve(Empty(50, 50), ModifyOptions{}, &target);
  EXPECT_EQ(none.st.unknowns, 0);
  EXPECT_TRUE(none.st.converged);
}

TEST(VdgmStability, EmptyMapAndASinglePixelImage) {
  const Solved e = Solve(Empty(20, 10), ModifyOptions{});
  EXPECT_EQ(e.st.unknowns, 0);
  EXPECT_TRUE(e.st.converged);
  DepthMap one = Empty(1, 1);
  one.depth[0] = 4.0f;
  for (Solver s : kAll) {
    ModifyOptions o;
    o.solver = s;
    const Solved r = Solve(one, o);
    EXPECT_NEAR(r.out.depth[0], 4.0, 1e-5);
  }
}

TEST(VdgmStability, NonFiniteAndNegativeDepthsAreNoSurface) {
  DepthMap in = testing::Sphere(40, 40, 20, 20, 15);
  At(in, 20, 20) = std::numeric_limits<float>::quiet_NaN();
  At(in, 21, 20) = -1.0f;
  At(in, 22, 20) = std::numeric_limits<float>::infinity();
  const Solved r = Solve(in, ModifyOptions{});
  EXPECT_TRUE(r.st.converged);
  EXPECT_TRUE(r.out.Has(20, 20));  // filled as the ring is, from its neighbours
  EXPECT_NEAR(At(r.out, 21, 20), At(r.out, 19, 20), 0.01);
}

TEST(VdgmStability, DepthsFarFromOneMetre) {
  for (double scale : {1e-3, 1e4}) {
    DepthMap in =
        testing::Sphere(80, 80, 40, 40, 30, 1.0 * scale, 0.002 * scale, 4, 0.001 * scale, 9);
    ModifyOptions o;
    o.jump_edge = 0.01 * scale;
    const Solved r = Solve(in, o);
    EXPECT_TRUE(r.st.converged) << scale;
    EXPECT_NEAR(At(r.out, 40, 40), scale, 0.005 * scale);
  }
}

TEST(VdgmStability, AVeryLargeRegionConverges) {
  // The whole image: a noisy sphere filling it, with a step across the lower part.
  DepthMap in = testing::Sphere(1024, 1024, 512, 512, 800, 2.0, 0.001, 0, 0.002, 11);
  for (int y = 601; y < 1024; ++y)
    for (int x = 0; x < 1024; ++x) At(in, x, y) += 0.5f;
  ModifyOptions o;
  o.solver = Solver::kMultigridCg;
  o.jump_edge = 0.1;
  const Solved r = Solve(in, o);
  EXPECT_TRUE(r.st.converged);
  EXPECT_EQ(r.st.unknowns, 1024 * 1024);
  EXPECT_LT(r.st.iterations, 60);
  std::printf("1024 x 1024: %d iterations, %.0f ms setup, %.0f ms solve\n", r.st.iterations,
              r.st.setup_ms, r.st.solve_ms);
}

}  // namespace
}  // namespace soi::vdgm
