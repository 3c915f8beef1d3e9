// API behaviour of the navigation spaces: ids, duplicates, neighbours, snapshots, removal and
// collapse, locators and nearest samples.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>
#include <set>
#include <thread>

#include "navspace_exact_checks.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/navspace/delaunay3.hpp"
#include "soi/common/navspace/sphere.hpp"

namespace soi::nav {
namespace {

using geom::Vec2d;
using geom::Vec3d;

std::vector<Sample2> RandomPlane(std::size_t n, std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  std::vector<Sample2> s;
  for (std::size_t i = 0; i < n; ++i) s.push_back({i, Vec2d(u(rng), u(rng))});
  return s;
}

TEST(NavspaceDelaunay2, EmptySpaceLocatesNothing) {
  Delaunay2 dt;
  EXPECT_EQ(dt.dimension(), -1);
  EXPECT_EQ(dt.locate(Vec2d(1, 2)).kind, LocateKind::kEmpty);
  EXPECT_TRUE(dt.nearest(Vec2d(0, 0), 3).empty());
}

TEST(NavspaceDelaunay2, SquareHasNeighboursEdgesAndTriangles) {
  Delaunay2 dt;
  EXPECT_EQ(dt.insert(10, Vec2d(0, 0)), 10u);
  dt.insert(11, Vec2d(1, 0));
  dt.insert(12, Vec2d(1, 1));
  dt.insert(13, Vec2d(0, 1));
  dt.insert(14, Vec2d(0.5, 0.4));
  EXPECT_EQ(dt.dimension(), 2);
  EXPECT_EQ(dt.neighbours(14), (std::vector<SampleId>{10, 11, 12, 13}));
  EXPECT_EQ(dt.edges().size(), 8u);
  const auto tris = dt.triangles();
  ASSERT_EQ(tris.size(), 4u);
  for (std::size_t k = 0; k < tris.size(); ++k) {
    for (std::size_t i = 0; i < 3; ++i) {
      const auto n = tris[k].neighbours[i];
      if (n < 0) continue;
      // The neighbour across the edge opposite ids[i] shares that edge and lists k back.
      const auto& o = tris[static_cast<std::size_t>(n)];
      EXPECT_NE(std::find(o.neighbours.begin(), o.neighbours.end(), static_cast<std::int64_t>(k)),
                o.neighbours.end());
      EXPECT_EQ(std::find(o.ids.begin(), o.ids.end(), tris[k].ids[i]), o.ids.end());
    }
  }
  EXPECT_EQ(testing::CheckEmptyCircles(dt), "");
}

TEST(NavspaceDelaunay2, RejectsBadInputNamingTheSample) {
  Delaunay2 dt;
  dt.insert(1, Vec2d(0, 0));
  EXPECT_THROW(dt.insert(1, Vec2d(1, 1)), std::invalid_argument);
  EXPECT_THROW(dt.insert(2, Vec2d(std::nan(""), 1)), std::invalid_argument);
  std::vector<Sample2> batch{{5, Vec2d(1, 0)}, {5, Vec2d(2, 0)}};
  try {
    dt.insert(batch);
    FAIL() << "duplicate id accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sample 1 has id 5"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dt.sampleCount(), 1u);  // nothing of the failed batch went in
  EXPECT_THROW(dt.remove(99), std::invalid_argument);
  EXPECT_THROW((void)dt.position(99), std::invalid_argument);
}

TEST(NavspaceDelaunay2, DuplicatesMergeIntoTheFirstAndSurviveRemoval) {
  Delaunay2 dt;
  std::vector<Sample2> batch{
      {7, Vec2d(0, 0)}, {3, Vec2d(1, 0)}, {9, Vec2d(0, 0)}, {4, Vec2d(0, 1)}, {2, Vec2d(0, 0)}};
  const auto merges = dt.insert(batch);
  EXPECT_EQ(merges, (std::vector<DuplicateMerge>{{2, 7}, {9, 7}}));
  EXPECT_EQ(dt.vertexCount(), 3u);
  EXPECT_EQ(dt.sampleCount(), 5u);
  EXPECT_EQ(dt.insert(20, Vec2d(1, 0)), 3u);  // a single insert onto an existing position
  EXPECT_EQ(dt.duplicates(), (std::vector<DuplicateMerge>{{2, 7}, {9, 7}, {20, 3}}));
  // Removing the owner hands the vertex to the earliest alias (9 came before 2 in the batch).
  dt.remove(7);
  EXPECT_EQ(dt.vertexOf(2), 9u);
  EXPECT_EQ(dt.vertexCount(), 3u);
  const Location loc = dt.locate(Vec2d(0, 0));
  EXPECT_EQ(loc.kind, LocateKind::kOnVertex);
  EXPECT_EQ(loc.weightOf(9), 1.0);
  dt.remove(9);
  dt.remove(2);
  EXPECT_EQ(dt.vertexCount(), 2u);
  EXPECT_EQ(dt.dimension(), 1);
}

TEST(NavspaceDelaunay2, CollapseRemovesUKeepsVAndNeedsAnEdge) {
  Delaunay2 dt;
  (void)dt.insert(RandomPlane(200, 3));
  const auto nb = dt.neighbours(0);
  ASSERT_FALSE(nb.empty());
  SampleId far = 0;
  for (SampleId id = 1; id < 200; ++id) {
    if (!std::binary_search(nb.begin(), nb.end(), id)) far = id;
  }
  EXPECT_THROW(dt.collapse(0, far), std::invalid_argument);
  EXPECT_EQ(dt.collapse(0, nb.front()), std::vector<SampleId>{0});
  EXPECT_FALSE(dt.contains(0));
  EXPECT_TRUE(dt.contains(nb.front()));
  EXPECT_TRUE(dt.isValid());
  EXPECT_EQ(testing::CheckEmptyCircles(dt), "");
}

TEST(NavspaceDelaunay2, InsertRemoveSequencesStayDelaunay) {
  Delaunay2 dt;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<SampleId> live;
  SampleId next = 0;
  for (int round = 0; round < 6; ++round) {
    for (int i = 0; i < 150; ++i) {
      // Snap to a 1/8 grid half of the time: co-circular quadruples and duplicates.
      Vec2d p(u(rng), u(rng));
      if (i % 2 == 0) p = (p * 8).array().round().matrix() / 8;
      dt.insert(next, p);
      live.push_back(next++);
    }
    std::shuffle(live.begin(), live.end(), rng);
    for (int i = 0; i < 70; ++i) {
      dt.remove(live.back());
      live.pop_back();
    }
    ASSERT_TRUE(dt.isValid()) << "round " << round;
    ASSERT_EQ(testing::CheckEmptyCircles(dt), "") << "round " << round;
    ASSERT_EQ(dt.sampleCount(), live.size());
  }
}

TEST(NavspaceDelaunay2, LocatorFollowsAPathAndAgreesWithUnhintedLocate) {
  Delaunay2 dt;
  (void)dt.insert(RandomPlane(3000, 5));
  const testing::Checker2 check(dt);
  Locator2 loc(dt);
  for (int i = 0; i <= 2000; ++i) {
    const double t = i / 2000.0;
    const Vec2d q(-1 + 12 * t, 5 + 4 * std::sin(6 * t));  // starts and ends outside the hull
    const Location a = loc.locate(q);
    const Location b = dt.locate(q);
    ASSERT_EQ(check.check(q, a), "") << i;
    ASSERT_EQ(a.kind, b.kind);
    for (int k = 0; k < a.size; ++k) {
      EXPECT_NEAR(a.weights[static_cast<std::size_t>(k)],
                  b.weightOf(a.ids[static_cast<std::size_t>(k)]), 1e-12);
    }
  }
  // Small steps: a couple of triangles per query on average.
  EXPECT_LT(loc.stepsWalked(), 2001u * 4);
}

TEST(NavspaceDelaunay2, NearestMatchesBruteForce) {
  Delaunay2 dt;
  const auto samples = RandomPlane(2000, 8);
  (void)dt.insert(samples);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-2.0, 12.0);
  for (int i = 0; i < 200; ++i) {
    const Vec2d q(u(rng), u(rng));
    std::vector<std::pair<double, SampleId>> all;
    all.reserve(samples.size());
    for (const auto& s : samples) all.emplace_back((s.position - q).squaredNorm(), s.id);
    std::sort(all.begin(), all.end());
    const auto got = dt.nearest(q, 8);
    ASSERT_EQ(got.size(), 8u);
    for (std::size_t k = 0; k < 8; ++k) EXPECT_EQ(got[k], all[k].second) << i << " " << k;
  }
}

TEST(NavspaceDelaunay3, BasicsNearestAndLocate) {
  Delaunay3 dt;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Sample3> s;
  for (SampleId i = 0; i < 800; ++i) s.push_back({i, Vec3d(u(rng), u(rng), u(rng))});
  s.push_back({800, s[5].position});
  EXPECT_EQ(dt.insert(s), (std::vector<DuplicateMerge>{{800, 5}}));
  EXPECT_EQ(dt.dimension(), 3);
  EXPECT_TRUE(dt.isValid());
  EXPECT_EQ(testing::CheckEmptySpheres(dt), "");
  const testing::Checker3 check(dt);
  Locator3 loc(dt);
  for (int i = 0; i < 300; ++i) {
    const Vec3d q(u(rng) * 1.4 - 0.2, u(rng) * 1.4 - 0.2, u(rng) * 1.4 - 0.2);
    ASSERT_EQ(check.check(q, loc.locate(q)), "") << i;
    std::vector<std::pair<double, SampleId>> all;
    for (std::size_t k = 0; k < 800; ++k) all.emplace_back((s[k].position - q).squaredNorm(), k);
    std::sort(all.begin(), all.end());
    const auto got = dt.nearest(q, 5);
    for (std::size_t k = 0; k < 5; ++k) EXPECT_EQ(got[k], all[k].second);
  }
  const auto nb = dt.neighbours(1);
  EXPECT_EQ(dt.collapse(1, nb.back()), std::vector<SampleId>{1});
  EXPECT_TRUE(dt.isValid());
  EXPECT_EQ(!dt.tetrahedra().empty(), true);
}

TEST(NavspaceSphere, BasicsNearestAndLocate) {
  SphereDelaunay dt;
  std::mt19937_64 rng(31);
  std::normal_distribution<double> g;
  std::vector<SphereSample> s;
  for (SampleId i = 0; i < 600; ++i) s.push_back({i, Vec3d(g(rng), g(rng), g(rng))});
  s.push_back({600, 3.0 * s[7].position});  // same direction, other length
  EXPECT_EQ(dt.insert(s), (std::vector<DuplicateMerge>{{600, 7}}));
  EXPECT_EQ(dt.dimension(), 2);
  EXPECT_TRUE(dt.isValid());
  EXPECT_EQ(testing::CheckEmptyCaps(dt), "");
  EXPECT_NEAR(dt.position(3).norm(), 1.0, 1e-15);
  const testing::CheckerSphere check(dt);
  SphereLocator loc(dt);
  for (int i = 0; i < 300; ++i) {
    const Vec3d q(g(rng), g(rng), g(rng));
    const Location l = loc.locate(q);
    ASSERT_EQ(check.check(q, l), "") << i;
    EXPECT_EQ(l.kind, LocateKind::kInside);  // the whole sphere is covered
    std::vector<std::pair<double, SampleId>> all;
    for (std::size_t k = 0; k < 600; ++k) {
      all.emplace_back((s[k].position.normalized() - q.normalized()).squaredNorm(), k);
    }
    std::sort(all.begin(), all.end());
    const auto got = dt.nearest(q, 4);
    for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(got[k], all[k].second);
  }
  EXPECT_THROW(dt.insert(900, Vec3d::Zero()), std::invalid_argument);
  dt.remove(3);
  EXPECT_TRUE(dt.isValid());
  EXPECT_EQ(testing::CheckEmptyCaps(dt), "");
}

// Directions closer than the sphere's resolution merge during the spatially sorted insertion;
// whatever that order, the first of them in input order owns the vertex and the others follow it
// in input order.
TEST(NavspaceSphere, NearDuplicatesGoToTheFirstInInputOrder) {
  std::mt19937_64 rng(32);
  std::normal_distribution<double> g;
  std::vector<SphereSample> background;
  for (SampleId i = 0; i < 100; ++i) background.push_back({i, Vec3d(g(rng), g(rng), g(rng))});
  const Vec3d d(0.3, -0.7, 0.2);
  const std::array<Vec3d, 3> near{d, d + Vec3d(1e-9, 0, 0), 2.0 * d + Vec3d(0, 1e-9, 0)};
  std::array<std::size_t, 3> perm{0, 1, 2};
  do {
    SphereDelaunay dt;
    std::vector<SphereSample> s = background;
    for (std::size_t k = 0; k < 3; ++k) s.push_back({100 + k, near[perm[k]]});
    EXPECT_EQ(dt.insert(s), (std::vector<DuplicateMerge>{{101, 100}, {102, 100}}))
        << perm[0] << perm[1] << perm[2];
    EXPECT_EQ(dt.vertexCount(), 101u);
    dt.remove(100);
    EXPECT_EQ(dt.vertexOf(102), 101u);
    EXPECT_TRUE(dt.isValid());
  } while (std::next_permutation(perm.begin(), perm.end()));
}

}  // namespace
}  // namespace soi::nav

namespace soi::nav {
namespace {

// The exact checkers must reject wrong answers, or the suites built on them prove nothing.
TEST(NavspaceCheckers, RejectWrongLocations) {
  Delaunay2 dt;
  (void)dt.insert(RandomPlane(500, 12));
  const testing::Checker2 check(dt);
  const Vec2d q(5.0, 5.0);
  const Location good = dt.locate(q);
  ASSERT_EQ(check.check(q, good), "");
  Location bad = good;
  bad.ids[0] = (good.ids[0] + 1) % 500;  // another triangle's vertex
  EXPECT_NE(check.check(q, bad), "");
  bad = good;
  std::swap(bad.weights[0], bad.weights[1]);
  EXPECT_NE(check.check(q, bad), "");
  bad = good;
  bad.kind = LocateKind::kOnEdge;
  EXPECT_NE(check.check(q, bad), "");
  bad = good;
  bad.weights[0] += 1e-9;
  EXPECT_NE(check.check(q, bad), "");
  const Vec2d out(-5.0, 5.0);
  Location clamped = dt.locate(out);
  ASSERT_EQ(check.check(out, clamped), "");
  clamped.clamp_distance *= 1.01;
  EXPECT_NE(check.check(out, clamped), "");
  EXPECT_NE(check.check(out, good), "");  // an in-hull answer for an outside query
}

}  // namespace
}  // namespace soi::nav

namespace soi::nav {
namespace {

// Viewers query one space concurrently, each with its own locator, and get what one thread gets.
TEST(NavspaceThreads, LocatorsPerThreadAgreeWithSequentialLocation) {
  Delaunay2 dt;
  (void)dt.insert(RandomPlane(5000, 13));
  std::vector<Vec2d> queries;
  queries.reserve(4000);
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> u(-1.0, 11.0);
  for (int i = 0; i < 4000; ++i) queries.emplace_back(u(rng), u(rng));
  std::vector<Location> expected;
  expected.reserve(queries.size());
  for (const auto& q : queries) expected.push_back(dt.locate(q));
  std::vector<std::vector<Location>> got(3);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < got.size(); ++t) {
    threads.emplace_back([&, t] {
      Locator2 loc(dt);
      for (const auto& q : queries) got[t].push_back(loc.locate(q));
    });
  }
  for (auto& th : threads) th.join();
  for (const auto& g : got) {
    ASSERT_EQ(g.size(), expected.size());
    for (std::size_t i = 0; i < g.size(); ++i) {
      ASSERT_EQ(g[i].kind, expected[i].kind) << i;
      for (int k = 0; k < g[i].size; ++k) {
        const auto id = g[i].ids[static_cast<std::size_t>(k)];
        EXPECT_NEAR(g[i].weights[static_cast<std::size_t>(k)], expected[i].weightOf(id), 1e-12);
      }
    }
  }
}

TEST(NavspaceSequences, SphereAndSpacetimeInsertRemoveStayDelaunay) {
  std::mt19937_64 rng(15);
  std::normal_distribution<double> g;
  SphereDelaunay sphere;
  Delaunay3 st;
  std::vector<SampleId> live;
  SampleId next = 0;
  for (int round = 0; round < 4; ++round) {
    for (int i = 0; i < 120; ++i) {
      // Half on a ring and on time planes: co-circular / coplanar subsets.
      const double a = g(rng);
      const Vec3d d = i % 2 ? Vec3d(g(rng), g(rng), g(rng)) : Vec3d(std::cos(a), std::sin(a), 0.2);
      sphere.insert(next, d);
      st.insert(next, Vec3d(std::round(4 * g(rng)), std::round(4 * g(rng)), i % 3));
      live.push_back(next++);
    }
    std::shuffle(live.begin(), live.end(), rng);
    for (int i = 0; i < 60; ++i) {
      sphere.remove(live.back());
      st.remove(live.back());
      live.pop_back();
    }
    ASSERT_TRUE(sphere.isValid()) << round;
    ASSERT_EQ(testing::CheckEmptyCaps(sphere), "") << round;
    ASSERT_TRUE(st.isValid()) << round;
    ASSERT_EQ(testing::CheckEmptySpheres(st), "") << round;
  }
}

}  // namespace
}  // namespace soi::nav
