// The tree on degenerate captures: duplicate positions (a cart that stood still), collinear
// viewpoints (a single row), a single image, two images; and the whole round trip on them.
#include <gtest/gtest.h>

#include <fstream>

#include "sea_test_capture.hpp"
#include "soi/host/sea/tree.hpp"

namespace soi::sea {
namespace {

TEST(SeaTreeStability, DuplicatePositions) {
  std::vector<geom::Vec2d> vp = {{0, 0}, {0, 0}, {0, 0}, {1, 0}, {1, 0}, {0, 1}, {1, 1}};
  auto t = BuildTree(vp, {});
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->nodes.size(), 2 * vp.size() - 1);
  EXPECT_EQ(CheckTree(*t, 5), "");
}

TEST(SeaTreeStability, AllAtOnePosition) {
  std::vector<geom::Vec2d> vp(9, geom::Vec2d(2.5, -1.0));
  TreeOptions o;
  o.levels_per_reference = 2;
  auto t = BuildTree(vp, o);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(CheckTree(*t, 2), "");
}

TEST(SeaTreeStability, CollinearViewpoints) {
  std::vector<geom::Vec2d> vp;
  vp.reserve(40);
  for (int i = 0; i < 40; ++i) vp.emplace_back(0.05 * i, 2.0);
  auto t = BuildTree(vp, {});
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(CheckTree(*t, 5), "");
  EXPECT_LE(t->depth, 12);  // a row of equal gaps still builds a shallow tree
}

TEST(SeaTreeStability, FarFromTheOrigin) {
  std::vector<geom::Vec2d> vp;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) vp.emplace_back(1e6 + 0.05 * i, -1e6 + 0.05 * j);
  auto t = BuildTree(vp, {});
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(CheckTree(*t, 5), "");
}

TEST(SeaTreeStability, SingleAndTwoImages) {
  auto one = BuildTree({{0, 0}}, {});
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->nodes.size(), 1u);
  EXPECT_EQ(one->nodes[0].kind, NodeKind::kReference);
  EXPECT_EQ(CheckTree(*one, 5), "");
  auto two = BuildTree({{0, 0}, {0.05, 0}}, {});
  ASSERT_TRUE(two.ok());
  EXPECT_EQ(two->nodes.size(), 3u);
  EXPECT_EQ(CheckTree(*two, 5), "");
}

// Every degenerate capture compresses and decodes back.
TEST(SeaTreeStability, DegenerateCapturesRoundTrip) {
  const auto grid = testing::RenderGrid(3, 1, 0.05, 32);
  for (int n : {1, 2, 3}) {
    testing::SmallCapture c = grid;
    c.poses.resize(static_cast<std::size_t>(n));
    c.images.resize(static_cast<std::size_t>(n));
    if (n == 3) c.poses[2] = c.poses[1];  // a duplicate position
    const std::string path = testing::TempPath(std::to_string(n) + ".soi");
    CompressOptions o;
    o.predictor = PredictorKind::kProxyWarp;
    o.threads = 1;
    auto sum = Compress(c.Input(), o, path);
    ASSERT_TRUE(sum.ok()) << sum.status().ToString();
    auto f = SeaFile::Open(path);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    auto dec = SeaDecoder::Create((*f)->directory());
    ASSERT_TRUE(dec.ok());
    for (std::size_t k = 0; k < (*f)->directory().nodes().size(); ++k) {
      auto img = (*dec)->DecodeNode(static_cast<std::int32_t>(k),
                                    [&](std::int32_t b) { return (*f)->ReadBlob(b); });
      ASSERT_TRUE(img.ok()) << img.status().ToString();
    }
    std::filesystem::remove(path);
  }
}

}  // namespace
}  // namespace soi::sea
