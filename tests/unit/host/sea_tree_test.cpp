// The multiresolution tree's structure (vis2002 section 5): GIVEN capture viewpoints, WHEN the
// tree is built by half-edge collapses, THEN every image is stored once at its highest node,
// placeholders point up the tree, residuals at the reference of their L-level subtree.
#include <gtest/gtest.h>

#include <random>

#include "soi/host/sea/tree.hpp"

namespace soi::sea {
namespace {

std::vector<geom::Vec2d> Grid(int nx, int ny, double s) {
  std::vector<geom::Vec2d> v;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) v.emplace_back(i * s, j * s);
  return v;
}

TEST(SeaTree, GridTreeHoldsItsInvariants) {
  const auto vp = Grid(8, 6, 0.05);
  TreeOptions o;
  auto t = BuildTree(vp, o);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->nodes.size(), 2 * vp.size() - 1);
  EXPECT_EQ(t->collapses, vp.size() - 1);
  EXPECT_EQ(CheckTree(*t, 5), "");
  // The root's subtree bounds hold every viewpoint.
  const auto& b = t->nodes[static_cast<std::size_t>(t->root)].bounds;
  EXPECT_DOUBLE_EQ(b[0], 0.0);
  EXPECT_DOUBLE_EQ(b[1], 0.0);
  EXPECT_DOUBLE_EQ(b[2], 7 * 0.05);
  EXPECT_DOUBLE_EQ(b[3], 5 * 0.05);
  // A balanced-ish tree: shortest-edge collapses on a grid stay far from a chain.
  EXPECT_LE(t->depth, 16);
}

// A cart standing still records many frames at one viewpoint: they become a balanced subtree
// (depth log2 n), not a chain a prefetcher would have to hold whole to reach the last of them.
TEST(SeaTree, ManyCapturesAtOneViewpointStayShallow) {
  auto vp = Grid(6, 6, 0.05);
  vp.insert(vp.end(), 1000, geom::Vec2d(0.1, 0.1));
  vp.insert(vp.end(), 3, geom::Vec2d(0.2, 0.15));
  auto t = BuildTree(vp, TreeOptions{});
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->nodes.size(), 2 * vp.size() - 1);
  EXPECT_EQ(CheckTree(*t, 5), "");
  EXPECT_LE(t->depth, 10 + 16) << "1000 duplicates: log2 is 10, the grid's tree adds at most 16";
}

TEST(SeaTree, ReferencesSitEveryLLevels) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 3);
  std::vector<geom::Vec2d> vp;
  for (int i = 0; i < 60; ++i) vp.emplace_back(u(rng), u(rng));
  for (int L : {1, 2, 3, 5}) {
    TreeOptions o;
    o.levels_per_reference = L;
    auto t = BuildTree(vp, o);
    ASSERT_TRUE(t.ok());
    EXPECT_EQ(CheckTree(*t, L), "") << "L = " << L;
    for (const TreeNode& n : t->nodes) {
      if (n.kind == NodeKind::kPlaceholder) continue;
      if (n.level % L == 0) {
        EXPECT_EQ(n.kind, NodeKind::kReference);
      }
      if (n.kind == NodeKind::kResidual) {
        const TreeNode& r = t->nodes[static_cast<std::size_t>(n.image_node)];
        EXPECT_EQ(r.kind, NodeKind::kReference);
        // Its source is the image of its L-level subtree root (stored there or higher up).
        std::int32_t a = n.parent;
        while (t->nodes[static_cast<std::size_t>(a)].level % L != 0)
          a = t->nodes[static_cast<std::size_t>(a)].parent;
        EXPECT_EQ(t->nodes[static_cast<std::size_t>(a)].image, r.image);
      }
    }
    if (L == 1) {
      for (const TreeNode& n : t->nodes) EXPECT_NE(n.kind, NodeKind::kResidual);
    }
  }
}

TEST(SeaTree, PlaceholdersPointUpAtTheirImage) {
  auto t = BuildTree(Grid(5, 5, 1.0), {});
  ASSERT_TRUE(t.ok());
  int placeholders = 0;
  for (std::size_t k = 0; k < t->nodes.size(); ++k) {
    const TreeNode& n = t->nodes[k];
    if (n.kind != NodeKind::kPlaceholder) continue;
    ++placeholders;
    const TreeNode& owner = t->nodes[static_cast<std::size_t>(n.image_node)];
    EXPECT_EQ(owner.image, n.image);
    EXPECT_LT(owner.level, n.level);
    EXPECT_EQ(owner.position, n.position);
  }
  EXPECT_EQ(placeholders, 25 - 1);  // one per collapse
}

TEST(SeaTree, EnergyPriorityCollapsesMostSimilarFirst) {
  // Energy says images 0 and 3 are alike although 0 is nearer 1.
  const std::vector<geom::Vec2d> vp = {{0, 0}, {1, 0}, {0, 1.5}, {1.2, 1.2}};
  TreeOptions o;
  o.priority = CollapsePriority::kResidualEnergy;
  o.energy = [](std::uint32_t a, std::uint32_t b) {
    return (a == 0 && b == 3) || (a == 3 && b == 0) ? 0.0 : 1.0 + a + b;
  };
  auto t = BuildTree(vp, o);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(CheckTree(*t, 5), "");
  // The first collapse (node 4) joins images 0 and 3, if they are Delaunay neighbours.
  const TreeNode& first = t->nodes[4];
  const std::uint32_t a = t->nodes[static_cast<std::size_t>(first.children[0])].image;
  const std::uint32_t b = t->nodes[static_cast<std::size_t>(first.children[1])].image;
  EXPECT_TRUE((a == 0 && b == 3) || (a == 3 && b == 0)) << a << " " << b;
}

TEST(SeaTree, BadInputIsAnError) {
  EXPECT_EQ(BuildTree({}, {}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(BuildTree({{0, NAN}}, {}).status().code(), StatusCode::kInvalidArgument);
  TreeOptions o;
  o.levels_per_reference = 0;
  EXPECT_EQ(BuildTree({{0, 0}}, o).status().code(), StatusCode::kInvalidArgument);
  o = {};
  o.priority = CollapsePriority::kResidualEnergy;
  EXPECT_EQ(BuildTree({{0, 0}}, o).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace soi::sea
