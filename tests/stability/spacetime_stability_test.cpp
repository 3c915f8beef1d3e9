// The navigation space where its input is degenerate or unusual: synchronised cameras (every
// frame on exact time planes), offsets of whole frames, two cameras at one position, a camera
// far off the manifold, queries outside the hull, a 2-D grid, a grid whose rows coincide,
// cameras of different frame rates, one frame per camera, and a rig with no extent at all.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "soi/host/spacetime/navigation.hpp"
#include "spacetime_synthetic.hpp"

namespace soi::spacetime {
namespace {

constexpr double kFps = 25;

Result<NavigationSpace> BuildSpace(const Rig& rig, const std::vector<double>& offsets,
                                   int frames = 6, std::vector<double> fps = {}) {
  if (fps.empty()) fps.assign(rig.cameras.size(), kFps);
  return NavigationSpace::Build(rig, std::vector<int>(rig.cameras.size(), frames), fps,
                                testing::Offsets(rig, offsets));
}

// Every location is a convex combination that reproduces the (clamped) query.
void ExpectSaneLocation(const NavigationSpace& s, const NavPoint& p, const std::string& what) {
  const nav::Location l = s.Locate(p);
  ASSERT_GT(l.size, 0) << what;
  double sum = 0, u = 0, v = 0, t = 0;
  for (int k = 0; k < l.size; ++k) {
    const double w = l.weights[static_cast<std::size_t>(k)];
    ASSERT_TRUE(std::isfinite(w)) << what;
    EXPECT_GE(w, 0.0) << what;
    ASSERT_LT(l.ids[static_cast<std::size_t>(k)], s.frame_count()) << what;
    const NavPoint q = s.PointOf(l.ids[static_cast<std::size_t>(k)]);
    sum += w;
    u += w * q.u;
    v += w * q.v;
    t += w * q.time_s;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12) << what;
  if (!l.clamped && !l.degenerate) {
    EXPECT_NEAR(u, p.u, 1e-9) << what;
    EXPECT_NEAR(v, p.v, 1e-9) << what;
    EXPECT_NEAR(t, p.time_s, 1e-9) << what;
  }
}

// Random queries inside the common span and between the outer cameras.
void ExpectSaneInterior(const NavigationSpace& s, int cameras, std::uint32_t seed) {
  std::mt19937 rng(seed);
  double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
  for (int c = 0; c < cameras; ++c) {
    umin = std::min(umin, s.camera_coords(c).x());
    umax = std::max(umax, s.camera_coords(c).x());
    vmin = std::min(vmin, s.camera_coords(c).y());
    vmax = std::max(vmax, s.camera_coords(c).y());
  }
  std::uniform_real_distribution<double> uu(umin, umax), vv(vmin, vmax),
      tt(s.common_begin_s(), s.common_end_s());
  for (int k = 0; k < 200; ++k) {
    const NavPoint p{uu(rng), vv(rng), tt(rng)};
    ExpectSaneLocation(s, p, "query " + std::to_string(k));
    EXPECT_FALSE(s.Locate(p).clamped) << k;
  }
}

TEST(SpacetimeNavigationStability, SynchronisedCamerasOnExactTimePlanes) {
  const Rig rig = testing::ArcRig(5);
  Result<NavigationSpace> s = BuildSpace(rig, {0, 0, 0, 0, 0});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->frame_count(), 30u);
  EXPECT_TRUE(s->duplicates().empty());
  EXPECT_GT(s->simplex_count(), 0u);
  ExpectSaneInterior(*s, 5, 1);
  // On a time plane, between two cameras: an edge of two frames of that instant.
  const double u = 0.5 * (s->camera_coords(1).x() + s->camera_coords(2).x());
  const nav::Location l = s->Locate({u, 0, 2 / kFps});
  EXPECT_EQ(l.kind, nav::LocateKind::kOnEdge);
  EXPECT_NEAR(l.weightOf(s->id_of(1, 2)), 0.5, 1e-12);
  EXPECT_NEAR(l.weightOf(s->id_of(2, 2)), 0.5, 1e-12);
}

TEST(SpacetimeNavigationStability, OffsetsOfWholeFrames) {
  const Rig rig = testing::ArcRig(4);
  Result<NavigationSpace> s = BuildSpace(rig, {0, 1 / kFps, -2 / kFps, 1 / kFps});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_TRUE(s->duplicates().empty());
  EXPECT_NEAR(s->frame(s->id_of(1, 0)).time_s, s->frame(s->id_of(0, 1)).time_s, 1e-15);
  ExpectSaneInterior(*s, 4, 2);
  for (nav::SampleId id = 0; id < s->frame_count(); ++id)
    EXPECT_DOUBLE_EQ(s->Locate(s->PointOf(id)).weightOf(id), 1.0) << id;
}

TEST(SpacetimeNavigationStability, TwoCamerasAtOnePositionAreMerged) {
  Rig rig = testing::ArcRig(5);
  rig.cameras[3].position = rig.cameras[2].position;
  Result<NavigationSpace> s = BuildSpace(rig, {0, 0.01, 0.02, 0.02, -0.01});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  // cam_03's frames coincide with cam_02's (same place, same times): merged, reported.
  const std::vector<nav::DuplicateMerge> d = s->duplicates();
  ASSERT_EQ(d.size(), 6u);
  for (const nav::DuplicateMerge& m : d) {
    EXPECT_EQ(s->frame(m.alias).camera, 3);
    EXPECT_EQ(s->frame(m.vertex).camera, 2);
    EXPECT_EQ(s->frame(m.alias).index, s->frame(m.vertex).index);
  }
  EXPECT_NE(s->Describe().find("merged"), std::string::npos) << s->Describe();
  // The unit is still one step between distinct cameras.
  EXPECT_NEAR(std::abs(s->camera_coords(1).x() - s->camera_coords(0).x()), 1.0, 1e-9);
  EXPECT_EQ(s->camera_coords(3).x(), s->camera_coords(2).x());
  ExpectSaneInterior(*s, 5, 3);
  const nav::Location l = s->Locate(s->PointOf(s->id_of(3, 2)));
  EXPECT_DOUBLE_EQ(l.weightOf(s->id_of(2, 2)), 1.0);  // the vertex's owner
}

TEST(SpacetimeNavigationStability, ACameraFarOffTheManifold) {
  Rig rig = testing::ArcRig(5);
  // cam_02 on a ladder far above the others, cam_04 ten times farther away: a 1-D rig keeps
  // only their azimuths.
  const Rig plain = rig;
  rig.cameras[2].position = testing::RigPosition(rig.target, 3.5, 0, 60);
  rig.cameras[4].position = testing::RigPosition(rig.target, 35, 20, 0);
  Result<NavigationSpace> s = BuildSpace(rig, {0, 0.01, 0.02, -0.01, 0.005});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  Result<NavigationSpace> p = BuildSpace(plain, {0, 0.01, 0.02, -0.01, 0.005});
  ASSERT_TRUE(p.ok());
  for (int c = 0; c < 5; ++c) {
    EXPECT_TRUE(std::isfinite(s->camera_coords(c).x())) << c;
    EXPECT_EQ(s->camera_coords(c).y(), 0.0) << c;
  }
  EXPECT_NEAR(s->camera_coords(4).x(), p->camera_coords(4).x(), 1e-9);
  EXPECT_NEAR(s->camera_coords(2).x(), p->camera_coords(2).x(), 0.05);
  ExpectSaneInterior(*s, 5, 4);
}

TEST(SpacetimeNavigationStability, QueriesOutsideTheHullAreClampedAndFlagged) {
  const Rig rig = testing::ArcRig(5);
  Result<NavigationSpace> s = BuildSpace(rig, {0, 0.013, -0.021, 0.007, 0.033});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  double umax = -1e9;
  for (int c = 0; c < 5; ++c) umax = std::max(umax, s->camera_coords(c).x());
  const double t_mid = 0.5 * (s->common_begin_s() + s->common_end_s());
  const std::vector<std::pair<std::string, NavPoint>> outside = {
      {"before the first frame", {0, 0, -1.0}},
      {"after the last frame", {0, 0, 10.0}},
      {"beyond the last camera", {umax + 3, 0, t_mid}},
      {"both", {umax + 50, 0, -100}},
  };
  for (const auto& [what, p] : outside) {
    const nav::Location l = s->Locate(p);
    EXPECT_TRUE(l.clamped) << what;
    EXPECT_EQ(l.kind, nav::LocateKind::kOutsideHull) << what;
    EXPECT_GT(l.clamp_distance, 0.0) << what;
    ExpectSaneLocation(*s, p, what);
  }
  // Just inside is not clamped.
  EXPECT_FALSE(s->Locate({0, 0, t_mid}).clamped);
}

TEST(SpacetimeNavigationStability, AGridGivesTetrahedra) {
  const Rig rig = testing::GridRig(3, 4);
  std::vector<double> offsets;
  for (int k = 0; k < 12; ++k) offsets.push_back(0.003 * ((k * 7) % 5) - 0.006);
  Result<NavigationSpace> s = BuildSpace(rig, offsets, 4);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->manifold_dimension(), 2);
  EXPECT_GT(s->simplex_count(), 0u);
  EXPECT_NE(s->Describe().find("tetrahedra"), std::string::npos) << s->Describe();
  // One unit a step along a row and down a column.
  EXPECT_NEAR((s->camera_coords(1) - s->camera_coords(0)).norm(), 1.0, 0.02);
  EXPECT_NEAR((s->camera_coords(4) - s->camera_coords(0)).norm(), 1.0, 0.02);
  EXPECT_GT(std::abs(s->camera_coords(4).y() - s->camera_coords(0).y()), 0.9);
  ExpectSaneInterior(*s, 12, 5);
  // Inside a cell, between frames: four frames of the cell's cameras.
  const geom::Vec2d mid = 0.25 * (s->camera_coords(1) + s->camera_coords(2) + s->camera_coords(5) +
                                  s->camera_coords(6));
  const nav::Location l =
      s->Locate({mid.x(), mid.y(), 0.5 * (s->common_begin_s() + s->common_end_s())});
  EXPECT_EQ(l.size, 4);
  EXPECT_FALSE(l.clamped);
  EXPECT_FALSE(l.degenerate);
  for (nav::SampleId id = 0; id < s->frame_count(); ++id)
    EXPECT_DOUBLE_EQ(s->Locate(s->PointOf(id)).weightOf(id), 1.0) << id;
}

TEST(SpacetimeNavigationStability, SynchronisedGrid) {
  Result<NavigationSpace> s = BuildSpace(testing::GridRig(3, 3), std::vector<double>(9, 0.0), 3);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->manifold_dimension(), 2);
  ExpectSaneInterior(*s, 9, 6);
}

TEST(SpacetimeNavigationStability, AGridWhoseRowsCoincide) {
  // rows = 3 in rig.json, but every camera at one height: a degenerate (coplanar) 2-D space.
  Rig rig = testing::GridRig(3, 3);
  for (std::size_t k = 0; k < rig.cameras.size(); ++k)
    rig.cameras[k].position = testing::RigPosition(rig.target, 3.5 + 0.5 * rig.cameras[k].row,
                                                   (rig.cameras[k].column - 1) * 10.0, 0);
  Result<NavigationSpace> s = BuildSpace(rig, std::vector<double>(9, 0.0), 3);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_FALSE(s->duplicates().empty());  // the rows' cameras share directions
  const nav::Location l = s->Locate({0, 0, 1 / kFps});
  EXPECT_GT(l.size, 0);
  ExpectSaneLocation(*s, {0.3, 0, 1.5 / kFps}, "between");
}

TEST(SpacetimeNavigationStability, CamerasOfDifferentFrameRates) {
  const Rig rig = testing::ArcRig(3);
  Result<NavigationSpace> s = BuildSpace(rig, {0, 0.005, -0.01}, 8, {25, 30, 24});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_NEAR(s->frame(s->id_of(1, 3)).time_s, 3 / 30.0 + 0.005, 1e-12);
  EXPECT_NEAR(s->frame(s->id_of(2, 7)).time_s, 7 / 24.0 - 0.01, 1e-12);
  EXPECT_NEAR(s->common_end_s(), 7 / 30.0 + 0.005, 1e-12);
  ExpectSaneInterior(*s, 3, 7);
}

TEST(SpacetimeNavigationStability, OneFramePerCamera) {
  // Every frame at one instant: all on a line (a degenerate space along the cameras).
  const Rig rig = testing::ArcRig(4);
  Result<NavigationSpace> s = BuildSpace(rig, {0, 0, 0, 0}, 1);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const double u = 0.5 * (s->camera_coords(0).x() + s->camera_coords(1).x());
  const nav::Location l = s->Locate({u, 0, 0});
  EXPECT_TRUE(l.degenerate);
  EXPECT_NEAR(l.weightOf(s->id_of(0, 0)), 0.5, 1e-12);
  EXPECT_NEAR(l.weightOf(s->id_of(1, 0)), 0.5, 1e-12);
  ExpectSaneLocation(*s, {u, 0, 1.0}, "off the line");
}

TEST(SpacetimeNavigationStability, NearlyEqualTimes) {
  // Offsets a few ulps apart: nearly coincident time planes, exact predicates decide.
  const Rig rig = testing::ArcRig(4);
  Result<NavigationSpace> s = BuildSpace(rig, {0, 1e-15, -1e-15, 2e-15});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectSaneInterior(*s, 4, 8);
}

TEST(SpacetimeNavigationStability, EveryCameraAtOnePositionIsAClearError) {
  Rig rig = testing::ArcRig(4);
  for (RigCameraEntry& c : rig.cameras) c.position = rig.cameras[0].position;
  Result<NavigationSpace> s = BuildSpace(rig, {0, 0.01, 0.02, 0.03});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("one position"), std::string::npos) << s.status().message();
  // The same for cameras in one direction from the target at different distances.
  for (std::size_t k = 0; k < rig.cameras.size(); ++k)
    rig.cameras[k].position = testing::RigPosition(rig.target, 2.0 + static_cast<double>(k), 0, 0);
  s = BuildSpace(rig, {0, 0.01, 0.02, 0.03});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("one position"), std::string::npos) << s.status().message();
}

}  // namespace
}  // namespace soi::spacetime
