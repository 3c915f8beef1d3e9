// Zigzag planning on degenerate and extreme regions: corridors thinner than the spacing, many
// holes, a tiny region, collinear and duplicate vertices, rotated and far-offset coordinates.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "soi/cart/motion/plan_io.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"

namespace soi::cart::motion {
namespace {

Polygon2 Rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

Polygon2 Transform(const Polygon2& poly, double angle, const Vec2d& offset) {
  Polygon2 out;
  for (const Vec2d& p : poly) {
    out.emplace_back(std::cos(angle) * p.x() - std::sin(angle) * p.y() + offset.x(),
                     std::sin(angle) * p.x() + std::cos(angle) * p.y() + offset.y());
  }
  return out;
}

coverage::ZigzagOptions NoMargin(double spacing) {
  coverage::ZigzagOptions o;
  o.row_spacing = spacing;
  o.wall_margin = 0;
  return o;
}

void ExpectSound(const coverage::ZigzagPlan& plan, double min_coverage) {
  const coverage::WalkableRegion region(plan.region);
  EXPECT_GE(plan.stats.covered_fraction, min_coverage);
  auto check = [&](const Vec2d& a, const Vec2d& b) {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.01)));
    for (int k = 0; k <= n; ++k) {
      const Vec2d p = a + (b - a) * (static_cast<double>(k) / n);
      ASSERT_TRUE(region.Contains(p)) << p.transpose();
    }
  };
  for (const coverage::ZigzagRow& r : plan.rows) check(r.start, r.end);
  for (const auto& t : plan.transitions) {
    for (std::size_t k = 0; k + 1 < t.size(); ++k) check(t[k], t[k + 1]);
  }
}

TEST(MotionStability, CorridorThinnerThanTheSpacing) {
  // Two rooms joined by a 1 cm corridor; rows 5 cm apart, along the corridor and across it.
  const Polygon2 dumbbell{{0, 0}, {1, 0}, {1, 0.495}, {3, 0.495}, {3, 0}, {4, 0},
                          {4, 1}, {3, 1}, {3, 0.505}, {1, 0.505}, {1, 1}, {0, 1}};
  for (double angle : {0.0, std::numbers::pi / 2}) {
    coverage::ZigzagOptions o = NoMargin(0.05);
    o.row_angle = angle;
    auto plan = coverage::ZigzagPlanner(o).Plan(
        coverage::WalkableRegion({coverage::RegionPolygon{dumbbell, {}}}));
    ASSERT_TRUE(plan.ok()) << plan.status().ToString();
    ExpectSound(*plan, 0.985);
    // The corridor itself gets a row when rows run along it.
    if (angle == 0.0) {
      bool corridor_row = false;
      for (const coverage::ZigzagRow& r : plan->rows) {
        if (std::abs(r.start.y() - 0.5) < 0.004 && std::min(r.start.x(), r.end.x()) < 1.5 &&
            std::max(r.start.x(), r.end.x()) > 2.5)
          corridor_row = true;
      }
      EXPECT_TRUE(corridor_row);
    }
  }
  // A region thinner than the spacing everywhere: one row down its middle.
  auto strip =
      coverage::ZigzagPlanner(NoMargin(0.05))
          .Plan(coverage::WalkableRegion({coverage::RegionPolygon{Rect(0, 0, 3, 0.01), {}}}));
  ASSERT_TRUE(strip.ok()) << strip.status().ToString();
  ASSERT_EQ(strip->rows.size(), 1u);
  EXPECT_NEAR(strip->rows[0].start.y(), 0.005, 1e-9);
  EXPECT_GE(strip->stats.covered_fraction, 0.999);
}

TEST(MotionStability, ManyHoles) {
  coverage::RegionPolygon rp{Rect(0, 0, 6, 4), {}};
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 4; ++j) {
      const double x = 0.5 + i * 0.9 + 0.1 * (j % 2), y = 0.5 + j * 0.85;
      rp.holes.push_back(Transform(Rect(-0.15, -0.1, 0.15, 0.1), 0.3 * (i + j), Vec2d(x, y)));
    }
  }
  coverage::ZigzagOptions o = NoMargin(0.05);
  o.wall_margin = 0.02;
  auto plan = coverage::ZigzagPlanner(o).Plan(coverage::WalkableRegion({rp}));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ExpectSound(*plan, 0.99);
  EXPECT_GT(plan->cells.size(), 24u);
}

TEST(MotionStability, TinyRegion) {
  auto plan =
      coverage::ZigzagPlanner(NoMargin(0.03))
          .Plan(coverage::WalkableRegion({coverage::RegionPolygon{Rect(1, 1, 1.001, 1.001), {}}}));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ASSERT_EQ(plan->rows.size(), 1u);
  EXPECT_TRUE(std::isfinite(plan->stats.duration_s));
  // Shrunk away by the margin: a clear error, not an empty plan.
  coverage::ZigzagOptions o = NoMargin(0.03);
  o.wall_margin = 0.01;
  auto gone = coverage::ZigzagPlanner(o).Plan(
      coverage::WalkableRegion({coverage::RegionPolygon{Rect(1, 1, 1.001, 1.001), {}}}));
  ASSERT_FALSE(gone.ok());
  EXPECT_NE(gone.status().message().find("wall margin"), std::string::npos);
}

TEST(MotionStability, CollinearAndDuplicateVertices) {
  const Polygon2 poly{{0, 0}, {0.5, 0}, {0.5, 0}, {1, 0}, {2, 0},  {2, 0.5},
                      {2, 1}, {2, 1},   {1, 1},   {0, 1}, {0, 0.5}};
  coverage::ZigzagOptions o = NoMargin(0.04);
  o.wall_margin = 0.01;
  auto plan = coverage::ZigzagPlanner(o).Plan(
      coverage::WalkableRegion({coverage::RegionPolygon{poly, {}}}));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ExpectSound(*plan, 0.99);
  EXPECT_EQ(plan->cells.size(), 1u);
  // A self-crossing outline is refused by name.
  auto bow = coverage::ZigzagPlanner(o).Plan(
      coverage::WalkableRegion({coverage::RegionPolygon{{{0, 0}, {1, 1}, {1, 0}, {0, 1}}, {}}}));
  ASSERT_FALSE(bow.ok());
  EXPECT_NE(bow.status().message().find("not a simple polygon"), std::string::npos)
      << bow.status().message();
}

TEST(MotionStability, RotatedAndFarOffsetCoordinatesGiveTheSamePlan) {
  // An L-shaped room with a pillar, then the same rotated by 37 degrees and moved 10 km away.
  const Polygon2 ell{{0, 0}, {4, 0}, {4, 1.5}, {1.5, 1.5}, {1.5, 3}, {0, 3}};
  const Polygon2 pillar = Rect(0.6, 0.6, 0.9, 0.9);
  coverage::ZigzagOptions o = NoMargin(0.04);
  o.wall_margin = 0.03;
  auto base = coverage::ZigzagPlanner(o).Plan(
      coverage::WalkableRegion({coverage::RegionPolygon{ell, {pillar}}}));
  ASSERT_TRUE(base.ok()) << base.status().ToString();
  ExpectSound(*base, 0.99);
  const double angle = 37 * std::numbers::pi / 180;
  for (const Vec2d& offset : {Vec2d(0, 0), Vec2d(1e4, -1e4)}) {
    auto moved = coverage::ZigzagPlanner(o).Plan(coverage::WalkableRegion({coverage::RegionPolygon{
        Transform(ell, angle, offset), {Transform(pillar, angle, offset)}}}));
    ASSERT_TRUE(moved.ok()) << moved.status().ToString();
    ExpectSound(*moved, 0.99);
    // Equal up to the polygonal corners of the margin, which do not rotate with the region.
    EXPECT_NEAR(moved->stats.planned_area, base->stats.planned_area,
                2e-3 * base->stats.planned_area);
    EXPECT_NEAR(moved->stats.row_length, base->stats.row_length, 0.02 * base->stats.row_length);
    EXPECT_NEAR(static_cast<double>(moved->rows.size()), static_cast<double>(base->rows.size()),
                0.03 * base->rows.size());
  }
}

TEST(MotionStability, DisconnectedPiecesPlanTheOneHoldingTheStart) {
  const coverage::WalkableRegion two({coverage::RegionPolygon{Rect(0, 0, 1, 1), {}},
                                      coverage::RegionPolygon{Rect(3, 0, 5, 1), {}}});
  auto plan = coverage::ZigzagPlanner(NoMargin(0.05)).Plan(two, Vec2d(0.5, 0.5));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_NEAR(plan->stats.planned_area, 3.0, 1e-9);
  EXPECT_NEAR(plan->stats.unreachable_area, 2.0, 1e-9);
  for (const coverage::ZigzagRow& r : plan->rows) EXPECT_LE(r.start.x(), 1.0 + 1e-9);
  auto bigger = coverage::ZigzagPlanner(NoMargin(0.05)).Plan(two);
  ASSERT_TRUE(bigger.ok());
  EXPECT_NEAR(bigger->stats.unreachable_area, 1.0, 1e-9);
}

}  // namespace
}  // namespace soi::cart::motion
