// Floor geometry on the cases that break naive code: points exactly on walls and vertices,
// collinear walls, sight lines through corners and along walls, coordinates far from origin.
#include <gtest/gtest.h>

#include <random>

#include "soi/common/scene/floor.hpp"

namespace soi::scene {
namespace {

// A concave "U" with collinear vertices on its bottom edge (the wall is split in three).
const Polygon2 kU = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {3, 3},
                     {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}};

std::vector<Segment> Edges(const Polygon2& p) {
  std::vector<Segment> s;
  for (std::size_t i = 0; i < p.size(); ++i) s.push_back({p[i], p[(i + 1) % p.size()]});
  return s;
}

TEST(FloorStability, PointsOnVerticesAndEdgesAreBoundary) {
  for (const Vec2d& v : kU) EXPECT_EQ(Locate(kU, v), Where::kBoundary) << v.transpose();
  EXPECT_EQ(Locate(kU, {1.5, 0}), Where::kBoundary);
  EXPECT_EQ(Locate(kU, {1.5, 1}), Where::kBoundary);
  EXPECT_EQ(Locate(kU, {0, 1.7}), Where::kBoundary);
  EXPECT_EQ(Locate(kU, {1.5, 2}), Where::kOutside) << "in the notch";
  EXPECT_EQ(Locate(kU, {1.5, 0.5}), Where::kInside);
  // A ray from this point passes exactly through the reflex vertices (1, 1) and (2, 1).
  EXPECT_EQ(Locate(kU, {0.5, 1}), Where::kInside);
  EXPECT_EQ(Locate(kU, {-0.5, 1}), Where::kOutside);
  EXPECT_EQ(Locate(kU, {2.5, 1}), Where::kInside);
  EXPECT_EQ(Locate(kU, {-1, 0}), Where::kOutside) << "on the line of the bottom edge";
}

TEST(FloorStability, CollinearWallsAreSimpleButFoldsAreNot) {
  std::string why;
  EXPECT_TRUE(IsSimplePolygon(kU, &why)) << why;
  EXPECT_GT(SignedArea(kU), 0);
  EXPECT_DOUBLE_EQ(SignedArea(kU), 7.0);
  const Polygon2 fold = {{0, 0}, {2, 0}, {1, 0}, {1, 1}};
  EXPECT_FALSE(IsSimplePolygon(fold, &why));
  EXPECT_EQ(why, "edges 0 and 1 fold back onto each other");
  const Polygon2 touching = {{0, 0}, {2, 0}, {2, 2}, {1, 0}, {0, 2}};  // vertex on an edge
  EXPECT_FALSE(IsSimplePolygon(touching, &why));
  const Polygon2 flat = {{0, 0}, {1, 0}, {2, 0}};
  EXPECT_FALSE(IsSimplePolygon(flat, &why));
  // The triangulation drops the collinear vertices and covers the area exactly.
  const auto tris = TriangulatePolygon(kU);
  double area = 0;
  for (const auto& t : tris) area += SignedArea({kU[t[0]], kU[t[1]], kU[t[2]]});
  EXPECT_NEAR(area, 7.0, 1e-12);
}

TEST(FloorStability, SightLinesThroughCornersAndAlongWalls) {
  const auto walls = Edges(kU);
  EXPECT_TRUE(SightLineClear({0.5, 2}, {0.5, 0.5}, walls));
  EXPECT_FALSE(SightLineClear({0.5, 2}, {2.5, 2}, walls)) << "across the notch";
  EXPECT_TRUE(SightLineClear({0.5, 1}, {2.5, 1}, walls)) << "along the notch floor edge";
  EXPECT_TRUE(SightLineClear({0, 0}, {3, 0}, walls)) << "along the collinear bottom walls";
  EXPECT_TRUE(SightLineClear({0.5, 0.5}, {1.5, 1}, walls)) << "ending on a wall";
  EXPECT_TRUE(SightLineClear({0, 2}, {2, 0}, walls)) << "grazing reflex vertex (1, 1)";
  EXPECT_FALSE(SightLineClear({0.5, 0.5}, {1.5, 1.5}, walls)) << "through (1, 1) into the notch";
  EXPECT_TRUE(SightLineClear({1, 1}, {1, 1}, walls)) << "degenerate sight line";
  // Through the vertex where a wall turns: the corner (3, 0) blocks a line from inside to out.
  EXPECT_FALSE(SightLineClear({2.5, 0.5}, {3.5, -0.5}, walls));
}

TEST(FloorStability, FarFromOriginAndRandomConsistency) {
  // The same U shifted 10 km away: answers must not change.
  const Vec2d off(1e4, -1e4);
  Polygon2 far = kU;
  for (auto& v : far) v += off;
  const auto walls = Edges(far);
  EXPECT_EQ(Locate(far, Vec2d(1.5, 1) + off), Where::kBoundary);
  EXPECT_EQ(Locate(far, Vec2d(0.5, 1) + off), Where::kInside);
  EXPECT_TRUE(SightLineClear(Vec2d(0, 2) + off, Vec2d(2, 0) + off, walls, 1e-7));
  EXPECT_FALSE(SightLineClear(Vec2d(0.5, 2) + off, Vec2d(2.5, 2) + off, walls, 1e-7));
  // Random pairs inside a convex room never see a wall in the way.
  const Polygon2 box = {{0, 0}, {4, 0}, {4, 3}, {0, 3}};
  const auto box_walls = Edges(box);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> ux(0, 4), uy(0, 3);
  for (int i = 0; i < 2000; ++i) {
    const Vec2d a(ux(rng), uy(rng)), b(ux(rng), uy(rng));
    ASSERT_NE(Locate(box, a), Where::kOutside);
    ASSERT_TRUE(SightLineClear(a, b, box_walls)) << a.transpose() << " " << b.transpose();
    // And a point mirrored outside is always hidden from one inside.
    ASSERT_FALSE(SightLineClear(a, Vec2d(-b.x() - 0.01, b.y()), box_walls));
  }
}

}  // namespace
}  // namespace soi::scene
