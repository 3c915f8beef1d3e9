// The prefetcher over a real sea container: GIVEN a small rendered gallery capture compressed
// by host/sea, WHEN a viewer stands inside it, THEN the cut built from the container's directory
// loads through the bandwidth-limited reader, decodes references and residuals (a residual's
// reference is an ancestor, so always cached) to the same images as the container's own decoder,
// the budget counts the decoded images, and a render through the cut equals a render from the
// decoded container once the cut has caught up.
#include <gtest/gtest.h>

#include <set>

#include "sea_test_capture.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/host/prefetch/prefetch_source.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/prefetch/sea_tree.hpp"
#include "soi/host/render/views.hpp"
#include "soi/host/sea/sea.hpp"

namespace soi::prefetch {
namespace {

struct Container {
  sea::testing::SmallCapture capture;
  std::string path;
  std::unique_ptr<sea::SeaFile> file;
  std::unique_ptr<sea::SeaDecoder> decoder;
  ~Container() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
  }
};

// 6 x 5 gallery frames 0.1 m apart at 64 px, references every 3rd level (so there are residuals
// two levels below their reference).
std::unique_ptr<Container> MakeContainer(const std::string& name) {
  auto c = std::make_unique<Container>();
  c->capture = sea::testing::RenderGrid(6, 5, 0.1, 64);
  c->path = sea::testing::TempPath(name);
  sea::CompressOptions co;
  co.predictor = sea::PredictorKind::kDifferencing;
  co.tree.levels_per_reference = 3;
  auto sum = sea::Compress(c->capture.Input(), co, c->path);
  EXPECT_TRUE(sum.ok()) << sum.status().ToString();
  auto file = sea::SeaFile::Open(c->path);
  EXPECT_TRUE(file.ok()) << file.status().ToString();
  if (!file.ok()) return c;
  c->file = std::move(*file);
  auto decoder = sea::SeaDecoder::Create(c->file->directory());
  EXPECT_TRUE(decoder.ok()) << decoder.status().ToString();
  if (decoder.ok()) c->decoder = std::move(*decoder);
  return c;
}

TEST(PrefetchSea, EveryResidualsReferenceIsAStoredAncestor) {
  auto c = MakeContainer("refs.soi");
  ASSERT_NE(c->decoder, nullptr);
  const sea::SeaDirectory& dir = c->file->directory();
  const PrefetchTree tree = FromSeaDirectory(dir);
  ASSERT_EQ(CheckPrefetchTree(tree, std::filesystem::file_size(c->path)), "");
  int residuals = 0, below_parent = 0;
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const sea::TreeNode& t = dir.nodes()[i].tree;
    if (t.kind != sea::NodeKind::kResidual) {
      EXPECT_EQ(tree.nodes[i].reference, kNoNode);
      continue;
    }
    ++residuals;
    const std::int32_t ref = tree.nodes[i].reference;
    ASSERT_EQ(ref, t.image_node);
    EXPECT_EQ(dir.node(ref).tree.kind, sea::NodeKind::kReference);
    std::int32_t a = tree.nodes[i].parent;
    while (a != kNoNode && a != ref) a = tree.nodes[static_cast<std::size_t>(a)].parent;
    EXPECT_EQ(a, ref) << "node " << i;
    if (ref != tree.nodes[i].parent) ++below_parent;
    // Decoded RGB at the header's size is what the budget counts.
    EXPECT_EQ(tree.nodes[i].memory, 64u * 64u * 3u);
  }
  EXPECT_GT(residuals, 10);
  EXPECT_GT(below_parent, 0) << "no residual more than one level below its reference";
  // A tree whose residual points at a non-ancestor is refused, naming the node.
  PrefetchTree broken = tree;
  for (std::size_t i = 0; i < broken.nodes.size(); ++i) {
    if (broken.nodes[i].reference == kNoNode) continue;
    for (std::size_t j = 0; j < broken.nodes.size(); ++j) {
      if (broken.nodes[j].stores_image() && broken.nodes[j].parent == static_cast<int>(i)) {
        broken.nodes[i].reference = static_cast<std::int32_t>(j);  // its own child
        const std::string e = CheckPrefetchTree(broken);
        EXPECT_NE(e.find("node " + std::to_string(i) + ": reference"), std::string::npos) << e;
        EXPECT_NE(e.find("not an ancestor"), std::string::npos) << e;
        return;
      }
    }
  }
}

TEST(PrefetchSea, CutOverAContainerDecodesLikeTheContainer) {
  auto c = MakeContainer("decode.soi");
  ASSERT_NE(c->decoder, nullptr);
  const sea::SeaDirectory& dir = c->file->directory();
  PrefetchTree tree = FromSeaDirectory(dir);
  ManualClock clock;
  auto reader = BandwidthReader::Open(c->path, {40e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 0.4;  // 32 decoded 64 px images (12288 bytes each) fit; the capture has 30
  auto cut =
      Cut::Create(tree, **reader, SeaBlobDecoder(dir, SeaImageDecoder(dir, *c->decoder)), o, clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  ViewerState v;
  v.position = c->capture.poses[8].translation().head<2>() + geom::Vec2d(0.04, 0.03);
  (*cut)->Update(v);
  while ((*cut)->Step()) {
  }
  const CutStats st = (*cut)->stats();
  EXPECT_EQ(st.load_errors, 0u) << st.last_error;
  EXPECT_EQ((*cut)->CheckInvariants(), "");
  EXPECT_EQ(st.bytes_cached, 30u * 64u * 64u * 3u);  // decoded bytes, not the blobs
  EXPECT_LT((*reader)->bytes_read(), st.bytes_cached);
  int compared = 0;
  for (std::int32_t node : (*cut)->cached_nodes()) {
    if (!tree.nodes[static_cast<std::size_t>(node)].stores_image()) continue;
    auto want = c->decoder->DecodeNode(node, [&](std::int32_t b) { return c->file->ReadBlob(b); });
    ASSERT_TRUE(want.ok()) << want.status().ToString();
    auto got = std::static_pointer_cast<const image::Image>((*cut)->image(node));
    ASSERT_NE(got, nullptr);
    EXPECT_TRUE(image::SameContent(*got, *want)) << "node " << node;
    ++compared;
  }
  EXPECT_EQ(compared, 30);
  nav::Delaunay2 all;
  std::vector<nav::Sample2> samples;
  for (std::size_t i = 0; i < c->capture.poses.size(); ++i) {
    samples.push_back({i, c->capture.poses[i].translation().head<2>()});
  }
  all.insert(samples);
  const nav::Location want = all.locate(v.position);
  const Surrounding got = (*cut)->Locate(v.position, nullptr);
  ASSERT_TRUE(got.inside);
  EXPECT_EQ(std::set<std::uint64_t>(want.ids.begin(), want.ids.begin() + want.size),
            std::set<std::uint64_t>(got.images.begin(), got.images.begin() + got.size));
}

TEST(PrefetchSea, ASmallDecodedBudgetKeepsResidualsDecodable) {
  auto c = MakeContainer("small.soi");
  ASSERT_NE(c->decoder, nullptr);
  const sea::SeaDirectory& dir = c->file->directory();
  ManualClock clock;
  auto reader = BandwidthReader::Open(c->path, {1e6, true}, clock);
  ASSERT_TRUE(reader.ok());
  CutOptions o;
  o.budget_mb = 8 * 64 * 64 * 3 / 1e6;  // 8 decoded images of 30
  auto cut = Cut::Create(FromSeaDirectory(dir), **reader,
                         SeaBlobDecoder(dir, SeaImageDecoder(dir, *c->decoder)), o, clock);
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  // A walk across the capture: every fetched residual finds its reference resident.
  for (int frame = 0; frame < 120; ++frame) {
    ViewerState v;
    v.position = {1.0 + 0.5 * frame / 120.0, 1.0 + 0.4 * frame / 120.0};
    v.velocity = {0.5, 0.4};
    (*cut)->Update(v);
    for (int s = 0; s < 4 && (*cut)->Step(); ++s) {
    }
    ASSERT_EQ((*cut)->CheckInvariants(), "") << "frame " << frame;
    ASSERT_LE((*cut)->stats().bytes_cached, (*cut)->budget_bytes());
  }
  const CutStats st = (*cut)->stats();
  EXPECT_EQ(st.load_errors, 0u) << st.last_error;
  EXPECT_GT(st.nodes_evicted, 0u);
  EXPECT_LE(st.cached_images, 8u);
}

// The renderer's reference: every image decoded by the container's own decoder.
std::unique_ptr<render::MemorySource> DecodedContainer(const Container& c) {
  const sea::SeaDirectory& dir = c.file->directory();
  auto cam = camera::CreateCameraModel(c.capture.spec);
  EXPECT_TRUE(cam.ok());
  auto src = std::make_unique<render::MemorySource>(std::move(*cam));
  for (std::size_t i = 0; i < dir.nodes().size(); ++i) {
    const sea::SeaNode& n = dir.nodes()[i];
    if (n.blob == sea::kNoNode) continue;
    auto img = c.decoder->DecodeNode(static_cast<std::int32_t>(i),
                                     [&](std::int32_t b) { return c.file->ReadBlob(b); });
    EXPECT_TRUE(img.ok()) << img.status().ToString();
    EXPECT_TRUE(src->Add(n.tree.image, n.T_world_camera,
                         std::make_shared<const image::Image>(std::move(*img)))
                    .ok());
  }
  return src;
}

TEST(PrefetchSource, RenderThroughTheCutEqualsRenderFromTheDecodedContainer) {
  auto c = MakeContainer("render.soi");
  ASSERT_NE(c->decoder, nullptr);
  PrefetchedSeaOptions po;
  po.prefetcher.cut.budget_mb = 1;  // the whole capture's 30 decoded images (0.37 MB)
  po.bytes_per_second = 20e6;
  auto sea = PrefetchedSea::Open(c->path, po);
  ASSERT_TRUE(sea.ok()) << sea.status().ToString();
  EXPECT_EQ((*sea)->all_nodes().size(), 30u);
  CutRendererOptions co;
  co.wait_idle_s = 10;  // offline: the cut catches up before each frame
  auto through_cut = CutRenderer::Create(**sea, nullptr, co);
  ASSERT_TRUE(through_cut.ok()) << through_cut.status().ToString();
  auto memory = DecodedContainer(*c);
  auto direct = render::NovelViewRenderer::Create(*memory, nullptr, co.renderer);
  ASSERT_TRUE(direct.ok()) << direct.status().ToString();

  render::ViewSpec spec;
  spec.kind = render::ViewKind::kCylindrical;
  spec.width = 96;
  spec.height = 32;
  auto view_cam = render::MakeViewCamera(spec, (*sea)->camera());
  ASSERT_TRUE(view_cam.ok()) << view_cam.status().ToString();
  const double z = c->capture.poses[0].translation().z();
  int frames = 0;
  for (const geom::Vec2d& q : {geom::Vec2d(1.23, 1.17), geom::Vec2d(1.41, 1.32)}) {
    const geom::SE3d T = render::ViewPose(spec, {q.x(), q.y(), z}, 0.3);
    for (render::Method m : {render::Method::kBlend, render::Method::kNearest}) {
      image::Image a, b;
      render::RenderInfo ia, ib;
      ASSERT_TRUE((*through_cut)->Render({view_cam->get(), T}, m, &a, &ia).ok());
      ASSERT_TRUE((*direct)->Render({view_cam->get(), T}, m, &b, &ib).ok());
      EXPECT_EQ(ia.images_missing, 0);
      EXPECT_GT(ia.covered_fraction, 0.3);  // the mirror sees about half the cylinder
      EXPECT_EQ(std::set<nav::SampleId>(ia.ids.begin(), ia.ids.begin() + ia.images_used),
                std::set<nav::SampleId>(ib.ids.begin(), ib.ids.begin() + ib.images_used));
      EXPECT_TRUE(image::SameContent(a, b)) << render::MethodName(m) << " at " << q.transpose();
      ++frames;
    }
  }
  EXPECT_EQ(frames, 4);
  EXPECT_EQ((*through_cut)->source().nodes().size(), 30u);
  EXPECT_EQ((*sea)->prefetcher().stats().load_errors, 0u);
}

TEST(PrefetchSource, BeforeTheCutCatchesUpTheRenderStillHasImages) {
  auto c = MakeContainer("early.soi");
  ASSERT_NE(c->decoder, nullptr);
  PrefetchedSeaOptions po;
  po.prefetcher.cut.budget_mb = 1;
  po.bytes_per_second = 2e4;  // a few blobs a second: the first frames see a coarse cut
  auto sea = PrefetchedSea::Open(c->path, po);
  ASSERT_TRUE(sea.ok()) << sea.status().ToString();
  auto r = CutRenderer::Create(**sea, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  render::ViewSpec spec;
  spec.kind = render::ViewKind::kCylindrical;
  spec.width = 64;
  spec.height = 16;
  auto view_cam = render::MakeViewCamera(spec, (*sea)->camera());
  ASSERT_TRUE(view_cam.ok());
  const geom::SE3d T =
      render::ViewPose(spec, {1.23, 1.17, c->capture.poses[0].translation().z()}, 0);
  image::Image out;
  render::RenderInfo info;
  // Graceful degradation: whatever the cut holds (at least the root) is drawn.
  ASSERT_TRUE((*r)->Render({view_cam->get(), T}, render::Method::kBlend, &out, &info).ok());
  EXPECT_GE(info.images_used, 1);
  EXPECT_EQ(info.images_missing, 0);
  EXPECT_LT((*r)->source().nodes().size(), 30u);
}

}  // namespace
}  // namespace soi::prefetch
