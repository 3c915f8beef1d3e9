// The prefetcher over a real sea container: GIVEN a small rendered gallery capture compressed
// by host/sea, WHEN a viewer stands inside it, THEN the cut built from the container's directory
// loads through the bandwidth-limited reader, decodes references and residuals (a residual's
// reference is an ancestor, so always cached) to the same images as the container's own decoder,
// and the triangle around the viewer is the finest one.
#include <gtest/gtest.h>

#include <set>

#include "sea_test_capture.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/prefetch/sea_tree.hpp"
#include "soi/host/sea/sea.hpp"

namespace soi::prefetch {
namespace {

TEST(PrefetchSea, CutOverAContainerDecodesLikeTheContainer) {
  const auto capture = sea::testing::RenderGrid(6, 5, 0.1, 64);
  const std::string path = sea::testing::TempPath("prefetch.soi");
  sea::CompressOptions co;
  co.predictor = sea::PredictorKind::kDifferencing;
  co.tree.levels_per_reference = 3;
  auto sum = sea::Compress(capture.Input(), co, path);
  ASSERT_TRUE(sum.ok()) << sum.status().ToString();
  auto file = sea::SeaFile::Open(path);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  const sea::SeaDirectory& dir = (*file)->directory();
  auto decoder = sea::SeaDecoder::Create(dir);
  ASSERT_TRUE(decoder.ok()) << decoder.status().ToString();

  PrefetchTree tree = FromSeaDirectory(dir);
  ASSERT_EQ(CheckPrefetchTree(tree, std::filesystem::file_size(path)), "");
  ManualClock clock;
  auto reader = BandwidthReader::Open(path, {40e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  Cut* cut_ptr = nullptr;
  DecodeFn images = [&](std::int32_t node,
                        std::span<const std::uint8_t> bytes) -> Result<DecodedImage> {
    const sea::TreeNode& t = dir.node(node).tree;
    if (t.kind == sea::NodeKind::kReference) {
      SOI_ASSIGN_OR_RETURN(image::Image img, (*decoder)->DecodeReference(node, bytes));
      return DecodedImage(std::make_shared<image::Image>(std::move(img)));
    }
    auto ref = std::static_pointer_cast<const image::Image>(cut_ptr->image(t.image_node));
    if (!ref)
      return FailedPrecondition("reference node " + std::to_string(t.image_node) + " not cached");
    SOI_ASSIGN_OR_RETURN(image::Image img, (*decoder)->DecodeResidual(node, *ref, bytes));
    return DecodedImage(std::make_shared<image::Image>(std::move(img)));
  };
  CutOptions o;
  o.budget_mb = 10;
  auto cut = Cut::Create(tree, **reader, SeaBlobDecoder(dir, images), o, clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  cut_ptr = cut->get();
  ViewerState v;
  v.position = capture.poses[8].translation().head<2>() + geom::Vec2d(0.04, 0.03);
  (*cut)->Update(v);
  while ((*cut)->Step()) {
  }
  const CutStats st = (*cut)->stats();
  EXPECT_EQ(st.load_errors, 0u) << st.last_error;
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  EXPECT_EQ((*reader)->bytes_read(), st.bytes_cached);  // each cached blob read once, nothing else
  int compared = 0;
  for (std::int32_t node : (*cut)->cached_nodes()) {
    if (!tree.nodes[static_cast<std::size_t>(node)].stores_image()) continue;
    auto want = (*decoder)->DecodeNode(node, [&](std::int32_t b) { return (*file)->ReadBlob(b); });
    ASSERT_TRUE(want.ok()) << want.status().ToString();
    auto got = std::static_pointer_cast<const image::Image>((*cut)->image(node));
    ASSERT_NE(got, nullptr);
    EXPECT_TRUE(image::SameContent(*got, *want)) << "node " << node;
    ++compared;
  }
  EXPECT_EQ(compared, 30);  // the budget holds the whole small capture
  nav::Delaunay2 all;
  std::vector<nav::Sample2> samples;
  for (std::size_t i = 0; i < capture.poses.size(); ++i) {
    samples.push_back({i, capture.poses[i].translation().head<2>()});
  }
  all.insert(samples);
  const nav::Location want = all.locate(v.position);
  const Surrounding got = (*cut)->Locate(v.position, nullptr);
  ASSERT_TRUE(got.inside);
  EXPECT_EQ(std::set<std::uint64_t>(want.ids.begin(), want.ids.begin() + want.size),
            std::set<std::uint64_t>(got.images.begin(), got.images.begin() + got.size));
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace soi::prefetch
