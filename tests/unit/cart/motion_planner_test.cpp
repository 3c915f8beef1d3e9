// Zigzag planner on the built-in scenes: coverage, containment, alternation, plan files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "soi/cart/motion/plan_io.hpp"
#include "soi/cart/motion/run_progress.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"
#include "soi/common/scene/floor.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::cart::motion {
namespace {

scene::Scene Load(const char* name) {
  auto s = scene::LoadScene(std::filesystem::path(SOI_SCENES_DIR) / name);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

// Every row and transition sampled every centimetre lies in the plan's region, which lies in
// the scene's walkable region.
void ExpectInside(const coverage::ZigzagPlan& plan, const scene::Scene& sc) {
  const scene::FloorPlan fp(sc);
  const coverage::WalkableRegion region(plan.region);
  auto check = [&](const Vec2d& a, const Vec2d& b, const std::string& what) {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.01)));
    for (int k = 0; k <= n; ++k) {
      const Vec2d p = a + (b - a) * (static_cast<double>(k) / n);
      ASSERT_TRUE(region.Contains(p)) << what << " leaves the plan region at " << p.transpose();
      ASSERT_TRUE(fp.IsWalkable(p))
          << what << " leaves the scene's walkable region at " << p.transpose();
    }
  };
  for (std::size_t i = 0; i < plan.rows.size(); ++i) {
    check(plan.rows[i].start, plan.rows[i].end, "row " + std::to_string(i));
  }
  for (std::size_t i = 0; i < plan.transitions.size(); ++i) {
    const auto& t = plan.transitions[i];
    ASSERT_GE(t.size(), 2u);
    EXPECT_LT((t.front() - plan.rows[i].end).norm(), 1e-9);
    EXPECT_LT((t.back() - plan.rows[i + 1].start).norm(), 1e-9);
    for (std::size_t k = 0; k + 1 < t.size(); ++k)
      check(t[k], t[k + 1], "transition " + std::to_string(i));
  }
}

// Within a cell, consecutive rows run in opposite directions and are `spacing` apart.
void ExpectAlternating(const coverage::ZigzagPlan& plan) {
  for (const coverage::ZigzagCell& c : plan.cells) {
    for (int k = c.first_row; k + 1 < c.first_row + c.row_count; ++k) {
      const Vec2d d0 = plan.rows[k].end - plan.rows[k].start,
                  d1 = plan.rows[k + 1].end - plan.rows[k + 1].start;
      if (d0.norm() < 1e-3 || d1.norm() < 1e-3) continue;
      EXPECT_LT(d0.dot(d1), 0) << "rows " << k << " and " << k + 1 << " run the same way";
      const Vec2d u = d0.normalized();
      const double gap = std::abs(u.x() * (plan.rows[k + 1].start - plan.rows[k].start).y() -
                                  u.y() * (plan.rows[k + 1].start - plan.rows[k].start).x());
      const int area = plan.rows[k].dense_area;
      EXPECT_NEAR(gap,
                  area >= 0 ? plan.options.dense_areas[static_cast<std::size_t>(area)].row_spacing
                            : plan.options.row_spacing,
                  1e-6);
    }
  }
}

TEST(MotionPlanner, OfficeCoversWalkableAreaAndStaysInside) {
  const scene::Scene sc = Load("office.yaml");
  auto region = coverage::WalkableRegionFromScene(sc, 0.0);
  ASSERT_TRUE(region.ok()) << region.status().ToString();
  // 4 x 3 m room, 0.3 m margin, minus the grown desk and cabinet.
  EXPECT_GT(region->Area(), 4.0);
  EXPECT_LT(region->Area(), 3.4 * 2.4);
  coverage::ZigzagOptions o;
  o.row_spacing = 0.03;
  o.wall_margin = 0.05;
  auto plan = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_GE(plan->stats.covered_fraction, 0.99);
  // The same measured independently of the planner's own figure, on a finer grid.
  EXPECT_GE(
      coverage::CoveredFraction(coverage::WalkableRegion(plan->region), plan->rows, 0.015, 0.004),
      0.99);
  ExpectInside(*plan, sc);
  ExpectAlternating(*plan);
  // Rows run along the room's long side (x) to keep the turns few.
  EXPECT_NEAR(std::abs(std::cos(plan->row_angle)), 1.0, 1e-6);
  EXPECT_GT(plan->stats.duration_s, plan->stats.path_length / o.speed);
  EXPECT_EQ(plan->stats.rows, static_cast<int>(plan->rows.size()));
}

TEST(MotionPlanner, NoExtraMarginCoversTheScenesWalkableRegion) {
  const scene::Scene sc = Load("office.yaml");
  auto region = coverage::WalkableRegionFromScene(sc, 0.0);
  ASSERT_TRUE(region.ok());
  coverage::ZigzagOptions o;
  o.wall_margin = 0;
  auto plan = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_GE(plan->stats.covered_fraction_of_input, 0.99);
  ExpectInside(*plan, sc);
}

TEST(MotionPlanner, GalleryConcaveRoomsAndObstacles) {
  const scene::Scene sc = Load("gallery.yaml");
  auto region = coverage::WalkableRegionFromScene(sc, 0.0);
  ASSERT_TRUE(region.ok()) << region.status().ToString();
  ASSERT_EQ(region->polygons().size(), 1u) << "the doorways connect the rooms";
  coverage::ZigzagOptions o;
  o.row_spacing = 0.04;
  auto plan = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_GE(plan->stats.covered_fraction, 0.99);
  EXPECT_GT(plan->cells.size(), 3u) << "obstacles and doorways split the sweep into cells";
  EXPECT_NEAR(plan->stats.unreachable_area, 0, 1e-9);
  ExpectInside(*plan, sc);
  ExpectAlternating(*plan);
}

// The demo's plan: the gallery at rows 1 m apart, and its cabinet again at 5 cm after the rest.
TEST(MotionPlanner, ADenseAreaIsCoveredAgainAtItsOwnSpacingAfterTheRest) {
  const scene::Scene sc = Load("gallery.yaml");
  ASSERT_EQ(sc.dense_capture.size(), 1u) << "the gallery declares its dense area";
  auto region = coverage::WalkableRegionFromScene(sc, 0.0);
  ASSERT_TRUE(region.ok());
  coverage::ZigzagOptions o;
  o.row_spacing = 1.0;
  o.dense_areas.push_back(
      {sc.dense_capture[0].name, sc.dense_capture[0].area, sc.dense_capture[0].row_spacing});
  auto plan = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ExpectInside(*plan, sc);
  ExpectAlternating(*plan);
  const int dense = plan->stats.dense_rows;
  EXPECT_GT(dense, 20);
  // The dense rows come last, all inside the area.
  for (std::size_t i = 0; i < plan->rows.size(); ++i) {
    const coverage::ZigzagRow& r = plan->rows[i];
    EXPECT_EQ(r.dense_area >= 0, i >= plan->rows.size() - static_cast<std::size_t>(dense)) << i;
    if (r.dense_area < 0) continue;
    for (const Vec2d& p : {r.start, r.end})
      EXPECT_NE(scene::Locate(sc.dense_capture[0].area, p, 1e-6), scene::Where::kOutside)
          << "dense row " << i << " leaves its area at " << p.transpose();
  }
  // The area where the cart may drive is covered at its spacing.
  auto part = coverage::IntersectRegion(coverage::WalkableRegion(plan->region),
                                        sc.dense_capture[0].area, "the cabinet");
  ASSERT_TRUE(part.ok() && !part->empty());
  std::vector<coverage::ZigzagRow> rows;
  for (const coverage::ZigzagRow& r : plan->rows)
    if (r.dense_area == 0) rows.push_back(r);
  const double covered = coverage::CoveredFraction(*part, rows, 0.5 * 0.05 + 1e-6, 0.005);
  std::printf("dense area: %d rows, %.1f %% of %.2f m^2 within 2.5 cm of one\n", dense,
              100 * covered, part->Area());
  EXPECT_GE(covered, 0.99);

  // Kept by the plan file.
  auto back = PlanFromJson(PlanToJson(*plan), "dense.json");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(PlanHash(*back), PlanHash(*plan));
  ASSERT_EQ(back->options.dense_areas.size(), 1u);
  EXPECT_EQ(back->options.dense_areas[0].name, sc.dense_capture[0].name);
  EXPECT_EQ(back->stats.dense_rows, dense);
  EXPECT_EQ(back->rows.back().dense_area, 0);

  // An area off the floor says which and where the cart may drive.
  coverage::ZigzagOptions off = o;
  off.dense_areas[0] = {"car park", {{20, 20}, {21, 20}, {21, 21}, {20, 21}}, 0.05};
  auto refused = coverage::ZigzagPlanner(off).Plan(*region);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("dense area 0 ('car park') does not meet"),
            std::string::npos)
      << refused.status().message();
  off.dense_areas[0].row_spacing = 0;
  EXPECT_NE(coverage::ZigzagPlanner(off).Plan(*region).status().message().find(
                "dense_areas[0] ('car park').row_spacing"),
            std::string::npos);
}

TEST(MotionPlanner, GivenAngleIsUsed) {
  const scene::Scene sc = Load("office.yaml");
  auto region = coverage::WalkableRegionFromScene(sc, 0.0);
  ASSERT_TRUE(region.ok());
  coverage::ZigzagOptions o;
  o.row_angle = 0.3;
  o.row_spacing = 0.05;
  auto plan = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_NEAR(plan->row_angle, 0.3, 1e-12);
  EXPECT_GE(plan->stats.covered_fraction, 0.99);
  const Vec2d d = plan->rows[0].end - plan->rows[0].start;
  EXPECT_NEAR(std::abs(std::sin(std::atan2(d.y(), d.x()) - 0.3)), 0, 1e-9);
  ExpectInside(*plan, sc);
}

TEST(MotionPlanner, OptionsValidatedUpFront) {
  const scene::Scene sc = Load("office.yaml");
  auto region = coverage::WalkableRegionFromScene(sc, 0.0);
  ASSERT_TRUE(region.ok());
  coverage::ZigzagOptions o;
  o.row_spacing = 0;
  auto plan = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_FALSE(plan.ok());
  EXPECT_NE(plan.status().message().find("row_spacing"), std::string::npos)
      << plan.status().message();
  o = {};
  o.speed = -1;
  EXPECT_NE(coverage::ZigzagPlanner(o).Plan(*region).status().message().find("speed"),
            std::string::npos);
  o = {};
  o.wall_margin = 3;  // nothing left of a 4 x 3 room
  auto gone = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_FALSE(gone.ok());
  EXPECT_NE(gone.status().message().find("wall margin"), std::string::npos)
      << gone.status().message();
  EXPECT_FALSE(coverage::ZigzagPlanner({}).Plan(coverage::WalkableRegion()).ok());
}

TEST(MotionPlanner, PlanFileRoundTripAndErrors) {
  const scene::Scene sc = Load("office.yaml");
  auto region = coverage::WalkableRegionFromScene(sc, 0.0);
  ASSERT_TRUE(region.ok());
  coverage::ZigzagOptions o;
  o.row_spacing = 0.05;
  auto plan = coverage::ZigzagPlanner(o).Plan(*region);
  ASSERT_TRUE(plan.ok());
  const auto dir = std::filesystem::path(::testing::TempDir()) / "motion_plan_io";
  std::filesystem::create_directories(dir);
  const auto file = dir / "plan.json";
  ASSERT_TRUE(SavePlan(file, *plan).ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "plan.json.tmp"));
  auto back = LoadPlan(file);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(PlanHash(*back), PlanHash(*plan));
  EXPECT_EQ(back->rows.size(), plan->rows.size());
  EXPECT_EQ(back->stats.covered_fraction, plan->stats.covered_fraction);

  std::string text = PlanToJson(*plan);
  auto bad = PlanFromJson(text.substr(0, text.size() / 2), "half.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("half.json"), std::string::npos);
  EXPECT_NE(bad.status().message().find("byte"), std::string::npos) << bad.status().message();
  // A moved row no longer matches the hash.
  std::string edited = text;
  const auto at = edited.find("\"rows\"");
  const auto digit = edited.find_first_of("123456789", at);
  edited[digit] = edited[digit] == '9' ? '8' : static_cast<char>(edited[digit] + 1);
  auto tampered = PlanFromJson(edited, "edited.json");
  ASSERT_FALSE(tampered.ok());
  EXPECT_NE(tampered.status().message().find("hash"), std::string::npos)
      << tampered.status().message();
  auto version = PlanFromJson(R"({"format_version": 7})", "v7.json");
  EXPECT_EQ(version.status().code(), StatusCode::kUnsupported);
  auto missing = PlanFromJson(R"({"format_version": 1, "kind": "soi.zigzag_plan"})", "m.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("options"), std::string::npos)
      << missing.status().message();
}

}  // namespace
}  // namespace soi::cart::motion
