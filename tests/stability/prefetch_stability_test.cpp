// The prefetcher on extreme cases: a budget below the root image, standing and absurdly fast
// viewers, a viewer far outside the capture hull, non-finite viewer input, a tree of one node, a
// budget of exactly the root's decoded image, decoded images near the 64-bit limit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "prefetch_tree_util.hpp"
#include "soi/host/prefetch/prefetcher.hpp"

namespace soi::prefetch {
namespace {

namespace fs = std::filesystem;

struct Setup {
  fs::path file;
  testing::Built built;
  ManualClock clock;
  std::unique_ptr<BandwidthReader> reader;
  ~Setup() {
    reader.reset();
    std::error_code ec;
    fs::remove(file, ec);
  }
};

std::unique_ptr<Setup> Make(int nx, int ny, const std::string& name) {
  auto s = std::make_unique<Setup>();
  std::vector<geom::Vec2d> vp;
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) vp.emplace_back(x * 0.1, y * 0.1);
  }
  s->built = testing::BuildMedianTree(vp, 5, [](std::int32_t, int, bool ref) {
    return ref ? std::uint64_t{3000} : std::uint64_t{800};
  });
  s->file = fs::temp_directory_path() /
            ("soi_prefetch_stab_" + name + "_" + std::to_string(::getpid()) + ".bin");
  EXPECT_TRUE(testing::WriteTreeFile(s->file, s->built.tree));
  auto r = BandwidthReader::Open(s->file, {1e6, true}, s->clock);
  EXPECT_TRUE(r.ok());
  s->reader = std::move(r).value();
  return s;
}

TEST(PrefetchStability, BudgetSmallerThanTheRootImageIsAClearError) {
  auto s = Make(4, 4, "budget");
  CutOptions o;
  o.budget_mb = 0.001;  // 1000 bytes; the root holds 3000 + header
  auto cut = Cut::Create(s->built.tree, *s->reader, testing::DecodeTestBlob, o, s->clock);
  ASSERT_FALSE(cut.ok());
  EXPECT_EQ(cut.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(cut.status().message().find("smaller than the root image (node"), std::string::npos)
      << cut.status().ToString();
  o.budget_mb = 0;
  EXPECT_FALSE(Cut::Create(s->built.tree, *s->reader, testing::DecodeTestBlob, o, s->clock).ok());
}

void Drive(Cut& cut, const ViewerState& v, int steps) {
  cut.Update(v);
  for (int i = 0; i < steps && cut.Step(); ++i) {
  }
}

TEST(PrefetchStability, ZeroAndHugeSpeedsKeepTheCutValid) {
  auto s = Make(12, 12, "speeds");
  CutOptions o;
  o.budget_mb = 0.03;
  auto cut = Cut::Create(s->built.tree, *s->reader, testing::DecodeTestBlob, o, s->clock);
  ASSERT_TRUE(cut.ok());
  ViewerState still;
  still.position = {0.5, 0.5};
  Drive(**cut, still, 1000);
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  EXPECT_TRUE((*cut)->Locate(still.position, nullptr).inside);
  for (double speed : {1e3, 1e9, 1e300}) {
    ViewerState fast = still;
    fast.velocity = {speed, -speed};
    Drive(**cut, fast, 1000);
    EXPECT_EQ((*cut)->CheckInvariants(), "") << speed;
    for (std::int32_t n : (*cut)->fetch_list()) {
      const double p = (*cut)->probability(n);
      ASSERT_TRUE(std::isfinite(p) && p > 0 && p <= 1) << "speed " << speed << ": p " << p;
    }
  }
  ViewerState nan = still;
  nan.velocity = {std::numeric_limits<double>::quiet_NaN(), 0};
  nan.view_direction = std::numeric_limits<double>::infinity();
  Drive(**cut, nan, 1000);
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  for (std::int32_t n : (*cut)->fetch_list()) ASSERT_FALSE(std::isnan((*cut)->probability(n)));
  // Back to standing still: quality catches up (the triangle around the viewer is the finest).
  Drive(**cut, still, 100000);
  EXPECT_TRUE((*cut)->Locate(still.position, nullptr).inside);
}

TEST(PrefetchStability, AViewerOutsideTheCaptureHullGetsTheNearestBoundaryImages) {
  auto s = Make(10, 10, "outside");
  CutOptions o;
  o.budget_mb = 0.05;
  auto cut = Cut::Create(s->built.tree, *s->reader, testing::DecodeTestBlob, o, s->clock);
  ASSERT_TRUE(cut.ok());
  ViewerState far;
  far.position = {1e6, -3e5};
  Drive(**cut, far, 100000);
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  const Surrounding at = (*cut)->Locate(far.position, nullptr);
  EXPECT_FALSE(at.inside);
  EXPECT_GE(at.size, 1);
  EXPECT_NE(at.nearest_node, kNoNode);
  // The nearest corner of the capture, (0.9, 0), is the nearest cached image.
  EXPECT_EQ(at.nearest_image, 9u);
}

TEST(PrefetchStability, ATreeOfOneNode) {
  auto s = Make(1, 1, "one");
  ASSERT_EQ(s->built.tree.nodes.size(), 1u);
  CutOptions o;
  o.budget_mb = 1;
  auto cut = Cut::Create(s->built.tree, *s->reader, testing::DecodeTestBlob, o, s->clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  (*cut)->Update(ViewerState{});
  EXPECT_FALSE((*cut)->Step());
  EXPECT_TRUE((*cut)->fetch_list().empty());
  const Surrounding at = (*cut)->Locate({3, 4}, nullptr);
  EXPECT_FALSE(at.inside);
  EXPECT_EQ(at.size, 1);
  EXPECT_EQ(at.nearest_image, 0u);
  EXPECT_EQ((*cut)->CheckInvariants(), "");
}

TEST(PrefetchStability, ABudgetOfExactlyTheRootImageHoldsTheRootAlone) {
  auto s = Make(6, 6, "rootonly");
  const PrefetchNode& root = s->built.tree.nodes[static_cast<std::size_t>(s->built.tree.root)];
  CutOptions o;
  o.budget_mb = static_cast<double>(root.memory) / 1e6;
  auto cut = Cut::Create(s->built.tree, *s->reader,
                         testing::ReferenceCheckingDecoder(s->built.tree), o, s->clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  ViewerState v;
  v.position = {0.25, 0.25};
  v.velocity = {3, 0};
  (*cut)->Update(v);
  for (int i = 0; i < 50; ++i) (*cut)->Step();
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  EXPECT_EQ((*cut)->stats().cached_images, 1u);
  EXPECT_EQ((*cut)->stats().bytes_cached, root.memory);
  // Still an image to draw: the root, nearest and only.
  const Surrounding got = (*cut)->Locate(v.position, nullptr);
  EXPECT_EQ(got.nearest_node, s->built.tree.root);
}

TEST(PrefetchStability, DecodedSizesNearTheLimitDoNotWrapTheBudget) {
  auto s = Make(4, 4, "huge");
  PrefetchTree tree = s->built.tree;
  // Every node but the root claims nearly 2^64 bytes: none fits, none wraps the free count.
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    if (static_cast<std::int32_t>(i) != tree.root && tree.nodes[i].stores_image()) {
      tree.nodes[i].memory = std::numeric_limits<std::uint64_t>::max() - 10;
    }
  }
  CutOptions o;
  o.budget_mb = 1;
  auto cut = Cut::Create(tree, *s->reader, testing::DecodeTestBlob, o, s->clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  (*cut)->Update(ViewerState{});
  for (int i = 0; i < 20; ++i) (*cut)->Step();
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  EXPECT_LE((*cut)->stats().bytes_cached, (*cut)->budget_bytes());
}

}  // namespace
}  // namespace soi::prefetch
