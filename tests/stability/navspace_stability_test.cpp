// Degenerate and extreme input for the navigation spaces (docs/architecture.md, "The spine" and
// "Numerical care"): exact grids (co-circular quadruples), collinear points, duplicates, frames on
// exact time planes (coplanar quintuples), rings of view directions, uncovered parts of the sphere.
// Each result is checked with CGAL's is_valid and an independent exact empty-circle/sphere test,
// and queries, including ones exactly on edges and vertices, are verified with exact orientation
// tests.
#include <gtest/gtest.h>

#include <map>
#include <numbers>
#include <random>

#include "navspace_exact_checks.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/navspace/delaunay3.hpp"
#include "soi/common/navspace/sphere.hpp"

namespace soi::nav {
namespace {

using geom::Vec2d;
using geom::Vec3d;

std::vector<Sample2> Grid(int n, double step) {
  std::vector<Sample2> s;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      s.push_back({static_cast<SampleId>(j * n + i), Vec2d(i * step, j * step)});
    }
  }
  return s;
}

TEST(NavspaceStability, ExactGridLocatesOneHundredThousandQueries) {
  constexpr int kN = 100;
  constexpr double kStep = 0.25;  // keeps vertices, midpoints and cell centres exact in double
  Delaunay2 dt;
  EXPECT_TRUE(dt.insert(Grid(kN, kStep)).empty());
  ASSERT_EQ(dt.vertexCount(), static_cast<std::size_t>(kN * kN));
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptyCircles(dt), "");
  const testing::Checker2 check(dt);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-3.0, (kN - 1) * kStep + 3.0);
  std::uniform_int_distribution<int> cell(0, kN - 2);
  Locator2 loc(dt);
  std::map<LocateKind, int> kinds;
  for (int k = 0; k < 100000; ++k) {
    Vec2d q;
    const int i = cell(rng), j = cell(rng);
    switch (k % 5) {
      case 0: q = Vec2d(i, j) * kStep; break;              // a vertex
      case 1: q = Vec2d(i + 0.5, j) * kStep; break;        // a horizontal edge's midpoint
      case 2: q = Vec2d(i + 0.5, j + 0.5) * kStep; break;  // cell centre: on a diagonal
      default: q = Vec2d(u(rng), u(rng)); break;           // anywhere, some outside
    }
    const Location l = loc.locate(q);
    ASSERT_EQ(check.check(q, l), "") << "query " << k << " at " << q.transpose();
    ++kinds[l.kind];
  }
  EXPECT_GT(kinds[LocateKind::kOnVertex], 19000);
  EXPECT_GT(kinds[LocateKind::kOnEdge], 39000);
  EXPECT_GT(kinds[LocateKind::kInside], 10000);
  EXPECT_GT(kinds[LocateKind::kOutsideHull], 1000);
}

TEST(NavspaceStability, GridRemovalAndReinsertionKeepValidity) {
  Delaunay2 dt;
  const auto grid = Grid(40, 1.0);
  (void)dt.insert(grid);
  std::mt19937_64 rng(2);
  std::vector<SampleId> ids;
  ids.reserve(grid.size());
  for (const auto& s : grid) ids.push_back(s.id);
  std::shuffle(ids.begin(), ids.end(), rng);
  for (std::size_t k = 0; k < 800; ++k) dt.remove(ids[k]);
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptyCircles(dt), "");
  for (std::size_t k = 0; k < 400; ++k) dt.insert(ids[k], grid[ids[k]].position);
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptyCircles(dt), "");
  // Half-edge collapses along Delaunay edges, as the compression tree does.
  for (int k = 0; k < 300; ++k) {
    const auto e = dt.edges();
    const Edge pick = e[static_cast<std::size_t>(rng() % e.size())];
    (void)dt.collapse(pick.a, pick.b);
  }
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptyCircles(dt), "");
  EXPECT_EQ(dt.vertexCount(), 1600u - 800u + 400u - 300u);
}

TEST(NavspaceStability, CollinearSamplesInterpolateOnTheChain) {
  Delaunay2 dt;
  std::vector<Sample2> s;
  s.reserve(50);
  for (int i = 0; i < 50; ++i) s.push_back({static_cast<SampleId>(i), Vec2d(3 * i, 2 * i)});
  (void)dt.insert(s);
  EXPECT_EQ(dt.dimension(), 1);
  EXPECT_TRUE(dt.degenerate());
  EXPECT_TRUE(dt.isValid());
  EXPECT_TRUE(dt.triangles().empty());
  EXPECT_EQ(dt.edges().size(), 49u);
  EXPECT_EQ(dt.neighbours(10), (std::vector<SampleId>{9, 11}));

  Location l = dt.locate(Vec2d(3 * 10.25, 2 * 10.25));  // exactly on the line
  EXPECT_TRUE(l.degenerate);
  EXPECT_FALSE(l.clamped);
  EXPECT_EQ(l.kind, LocateKind::kOnEdge);
  EXPECT_NEAR(l.weightOf(10), 0.75, 1e-12);
  EXPECT_NEAR(l.weightOf(11), 0.25, 1e-12);

  l = dt.locate(Vec2d(30, 20));  // sample 10
  EXPECT_EQ(l.kind, LocateKind::kOnVertex);
  EXPECT_EQ(l.weightOf(10), 1.0);

  l = dt.locate(Vec2d(30 - 2, 20 + 3));  // off the line, projects onto sample 10
  EXPECT_EQ(l.kind, LocateKind::kOutsideHull);
  EXPECT_TRUE(l.clamped);
  EXPECT_NEAR(l.weightOf(10), 1.0, 1e-12);
  EXPECT_NEAR(l.clamp_distance, std::sqrt(13.0), 1e-12);

  l = dt.locate(Vec2d(-30, -20));  // beyond the end of the chain
  EXPECT_TRUE(l.clamped);
  EXPECT_EQ(l.weightOf(0), 1.0);

  // One off-line sample lifts the space to two dimensions, removing it drops it back.
  dt.insert(100, Vec2d(0, 5));
  EXPECT_EQ(dt.dimension(), 2);
  dt.remove(100);
  EXPECT_EQ(dt.dimension(), 1);
  EXPECT_TRUE(dt.isValid());
}

TEST(NavspaceStability, DuplicatesAreMergedDeterministically) {
  auto grid = Grid(20, 0.5);
  std::vector<Sample2> s;
  s.reserve(grid.size());
  for (const auto& g : grid) s.push_back(g);
  for (const auto& g : grid) s.push_back({g.id + 1000, g.position});  // every point twice
  for (int k = 0; k < 20; ++k) s.push_back({static_cast<SampleId>(5000 + k), grid[7].position});
  std::mt19937_64 rng(4);
  std::vector<Sample2> shuffled = s;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);

  Delaunay2 a, b;
  const auto ma = a.insert(s);
  const auto mb = b.insert(shuffled);
  EXPECT_EQ(a.vertexCount(), grid.size());
  EXPECT_EQ(ma.size(), grid.size() + 20);
  for (const auto& m : ma) {
    // In input order the grid sample came first at every position.
    EXPECT_EQ(m.vertex, m.alias >= 5000 ? 7 : m.alias - 1000);
  }
  // Shuffled input: the first occurrence in that order owns each position.
  std::map<std::pair<double, double>, SampleId> first;
  for (const auto& x : shuffled)
    first.emplace(std::make_pair(x.position.x(), x.position.y()), x.id);
  for (const auto& m : mb) {
    const Vec2d p = b.position(m.alias);
    EXPECT_EQ(m.vertex, first.at({p.x(), p.y()}));
  }
  EXPECT_TRUE(a.isValid());
  EXPECT_EQ(testing::CheckEmptyCircles(a), "");
  EXPECT_EQ(testing::CheckEmptyCircles(b), "");
  Delaunay2 c;
  EXPECT_EQ(c.insert(shuffled), mb);  // same input, same merges
}

TEST(NavspaceStability, SpacetimeOnThreeTimePlanes) {
  // A 12 x 12 camera grid recorded at three synchronised times: coplanar quintuples everywhere.
  Delaunay3 dt;
  std::vector<Sample3> s;
  for (int t = 0; t < 3; ++t) {
    for (int j = 0; j < 12; ++j) {
      for (int i = 0; i < 12; ++i) {
        s.push_back({static_cast<SampleId>(t * 1000 + j * 12 + i), Vec3d(i, j, t * 2.0)});
      }
    }
  }
  (void)dt.insert(s);
  EXPECT_EQ(dt.dimension(), 3);
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptySpheres(dt), "");
  const testing::Checker3 check(dt);
  Locator3 loc(dt);
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> c(0, 10), tt(0, 1);
  std::uniform_real_distribution<double> u(-1.0, 12.0), ut(-0.5, 4.5);
  std::map<LocateKind, int> kinds;
  for (int k = 0; k < 12000; ++k) {
    const int i = c(rng), j = c(rng), t = tt(rng);
    Vec3d q;
    switch (k % 6) {
      case 0: q = Vec3d(i, j, 2.0 * t); break;              // a frame
      case 1: q = Vec3d(i + 0.5, j, 2.0 * t); break;        // an edge midpoint in a time plane
      case 2: q = Vec3d(i, j, 2.0 * t + 1.0); break;        // midway between two frames in time
      case 3: q = Vec3d(i + 0.5, j + 0.5, 2.0 * t); break;  // cell centre in a time plane
      default: q = Vec3d(u(rng), u(rng), ut(rng)); break;
    }
    const Location l = loc.locate(q);
    ASSERT_EQ(check.check(q, l), "") << "query " << k << " at " << q.transpose();
    ++kinds[l.kind];
  }
  EXPECT_GT(kinds[LocateKind::kOnVertex], 1000);
  EXPECT_GT(kinds[LocateKind::kOnEdge] + kinds[LocateKind::kOnFacet], 3000);
  EXPECT_GT(kinds[LocateKind::kOutsideHull], 100);
  // Removing a whole time plane keeps a valid tetrahedralisation of the other two.
  for (int j = 0; j < 12; ++j) {
    for (int i = 0; i < 12; ++i) dt.remove(static_cast<SampleId>(2000 + j * 12 + i));
  }
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptySpheres(dt), "");
}

TEST(NavspaceStability, SpacetimeWithOneTimePlaneIsDegenerate) {
  Delaunay3 dt;
  std::vector<Sample3> s;
  for (int j = 0; j < 6; ++j) {
    for (int i = 0; i < 6; ++i) s.push_back({static_cast<SampleId>(j * 6 + i), Vec3d(i, j, 1.0)});
  }
  (void)dt.insert(s);
  EXPECT_EQ(dt.dimension(), 2);
  EXPECT_TRUE(dt.isValid());
  Location l = dt.locate(Vec3d(2.25, 3.5, 1.0));  // in the plane
  EXPECT_TRUE(l.degenerate);
  EXPECT_FALSE(l.clamped);
  ASSERT_EQ(l.size, 3);
  Vec3d p = Vec3d::Zero();
  for (int i = 0; i < 3; ++i)
    p += l.weights[static_cast<std::size_t>(i)] * dt.position(l.ids[static_cast<std::size_t>(i)]);
  EXPECT_NEAR((p - Vec3d(2.25, 3.5, 1.0)).norm(), 0.0, 1e-12);
  l = dt.locate(Vec3d(2.0, 3.0, 1.0));
  EXPECT_EQ(l.kind, LocateKind::kOnVertex);
  EXPECT_EQ(l.weightOf(20), 1.0);
  l = dt.locate(Vec3d(2.5, 3.0, 1.0));
  EXPECT_EQ(l.kind, LocateKind::kOnEdge);
  l = dt.locate(Vec3d(2.25, 3.5, 4.0));  // off the plane: projected onto it
  EXPECT_TRUE(l.clamped);
  EXPECT_NEAR(l.clamp_distance, 3.0, 1e-12);
  // A single camera over time: collinear frames.
  Delaunay3 line;
  for (int t = 0; t < 5; ++t) line.insert(static_cast<SampleId>(t), Vec3d(1.0, 2.0, t));
  EXPECT_EQ(line.dimension(), 1);
  l = line.locate(Vec3d(1.0, 2.0, 2.5));
  EXPECT_EQ(l.kind, LocateKind::kOnEdge);
  EXPECT_NEAR(l.weightOf(2), 0.5, 1e-12);
}

std::vector<SphereSample> Ring(int n, double z, SampleId first) {
  std::vector<SphereSample> s;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    s.push_back({first + static_cast<SampleId>(i), Vec3d(std::cos(a), std::sin(a), z)});
  }
  return s;
}

void CheckSphereQueries(const SphereDelaunay& dt, std::uint32_t seed, int count,
                        std::map<LocateKind, int>* kinds) {
  const testing::CheckerSphere check(dt);
  SphereLocator loc(dt);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  const auto tris = dt.triangles();
  for (int k = 0; k < count; ++k) {
    Vec3d q(g(rng), g(rng), g(rng));
    const auto& t = tris[static_cast<std::size_t>(rng() % tris.size())];
    if (k % 4 == 0) q = 2.0 * dt.position(t.ids[0]);  // exactly on a sample's ray
    const Location l = loc.locate(q);
    ASSERT_EQ(check.check(q, l), "") << "query " << k << " at " << q.transpose();
    ++(*kinds)[l.kind];
  }
}

TEST(NavspaceStability, RingOfDirectionsWithPoles) {
  for (const double z : {0.0, 0.5, -0.3}) {
    SphereDelaunay dt;
    auto s = Ring(72, z, 0);
    s.push_back({100, Vec3d(0, 0, 1)});
    s.push_back({101, Vec3d(0, 0, -1)});
    (void)dt.insert(s);
    EXPECT_EQ(dt.dimension(), 2);
    ASSERT_TRUE(dt.isValid()) << z;
    ASSERT_EQ(testing::CheckEmptyCaps(dt), "") << z;
    std::map<LocateKind, int> kinds;
    CheckSphereQueries(dt, 6, 4000, &kinds);
    EXPECT_GT(kinds[LocateKind::kOnVertex], 900);
    // Meridians from a pole to a ring sample: queries exactly on those edges.
    const testing::CheckerSphere check(dt);
    int on_edge = 0;
    for (SampleId i = 0; i < 72; ++i) {
      const Vec3d r = dt.position(i);
      const Vec3d q(r.x(), r.y(), r.z() + 0.25);  // in the plane of the pole, r and the centre
      const Location l = dt.locate(q);
      ASSERT_EQ(check.check(q, l), "") << i;
      on_edge += l.kind == LocateKind::kOnEdge ? 1 : 0;
    }
    EXPECT_EQ(on_edge, 72);
  }
}

TEST(NavspaceStability, RingAloneIsDegenerateAndInterpolatesOnArcs) {
  SphereDelaunay dt;
  (void)dt.insert(Ring(36, 0.0, 0));
  EXPECT_EQ(dt.dimension(), 1);
  EXPECT_TRUE(dt.degenerate());
  EXPECT_EQ(dt.edges().size(), 36u);
  EXPECT_EQ(dt.neighbours(0), (std::vector<SampleId>{1, 35}));
  const Vec3d a = dt.position(3), b = dt.position(4);
  Location l = dt.locate(a + b);  // on the equator between samples 3 and 4
  EXPECT_TRUE(l.degenerate);
  EXPECT_EQ(l.kind, LocateKind::kOnEdge);
  EXPECT_NEAR(l.weightOf(3), 0.5, 1e-9);
  l = dt.locate(Vec3d(a.x(), a.y(), 0.3));  // above sample 3: clamped onto it
  EXPECT_TRUE(l.clamped);
  EXPECT_NEAR(l.weightOf(3), 1.0, 1e-12);
  EXPECT_NEAR(l.clamp_distance, std::atan(0.3), 1e-9);
  dt.insert(50, Vec3d(0, 0, 1));
  EXPECT_EQ(dt.dimension(), 2);
  EXPECT_TRUE(dt.isValid());
}

TEST(NavspaceStability, UpperHemisphereClampsQueriesBelow) {
  // Cameras above the floor only: the lower part of the sphere is not covered.
  SphereDelaunay dt;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  std::vector<SphereSample> s;
  for (SampleId i = 0; i < 400; ++i) {
    Vec3d d(g(rng), g(rng), g(rng));
    d.z() = std::abs(d.z()) + 0.05;
    s.push_back({i, d});
  }
  (void)dt.insert(s);
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptyCaps(dt), "");
  std::map<LocateKind, int> kinds;
  CheckSphereQueries(dt, 8, 3000, &kinds);
  EXPECT_GT(kinds[LocateKind::kOutsideHull], 500);
  EXPECT_GT(kinds[LocateKind::kInside], 500);
  const Location l = dt.locate(Vec3d(0, 0, -1));
  EXPECT_TRUE(l.clamped);
  EXPECT_GT(l.clamp_distance, std::numbers::pi / 2 - 0.2);
}

TEST(NavspaceStability, NearlyEqualDirectionsMerge) {
  SphereDelaunay dt;
  dt.insert(1, Vec3d(1, 0, 0));
  EXPECT_EQ(dt.insert(2, Vec3d(1, 1e-9, 0)), 1u);  // below CGAL's on-sphere resolution
  EXPECT_EQ(dt.insert(3, Vec3d(1, 1e-3, 0)), 3u);
  EXPECT_EQ(dt.duplicates(), (std::vector<DuplicateMerge>{{2, 1}}));
}

TEST(NavspaceStability, FarFromTheOriginAndTinyCells) {
  // A grid far from the origin with a millimetre step: weights stay exact-ish.
  Delaunay2 dt;
  std::vector<Sample2> s;
  for (int j = 0; j < 30; ++j) {
    for (int i = 0; i < 30; ++i) {
      s.push_back({static_cast<SampleId>(j * 30 + i),
                   Vec2d(1e5 + i * 0.0009765625, -2e5 + j * 0.0009765625)});
    }
  }
  (void)dt.insert(s);
  ASSERT_TRUE(dt.isValid());
  ASSERT_EQ(testing::CheckEmptyCircles(dt), "");
  const testing::Checker2 check(dt);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.0, 29 * 0.0009765625);
  Locator2 loc(dt);
  for (int k = 0; k < 5000; ++k) {
    const Vec2d q(1e5 + u(rng), -2e5 + u(rng));
    ASSERT_EQ(check.check(q, loc.locate(q)), "") << k;
  }
}

}  // namespace
}  // namespace soi::nav
