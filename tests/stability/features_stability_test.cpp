// Feature globalization and the feature warp on the extreme cases: a single row of captures (a
// degenerate, collinear capture plane), every image at one place, textureless images, two
// images only, and a view with no features at all. Nothing crashes; each says what it found.
#include <gtest/gtest.h>

#include <memory>

#include "features_truth.hpp"
#include "soi/host/render/renderer.hpp"

namespace soi::features {
namespace {

TEST(FeatureStability, ASingleRowIsACollinearPlaneAndStillCorresponds) {
  const testing::TruthCapture c =
      testing::RenderRows("gallery.yaml", 10, 1, 0.08, 0.0, 256, 1.2, 1.5);
  GlobalizeOptions o;
  o.source_spacing_m = 0.25;
  GlobalizeStats st;
  auto set = Globalize(*c.camera, c.images, testing::LoaderOf(c), o, &st);
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  std::printf("single row: %zu sources, %zu tracks, %zu labels, %zu triangulated\n", st.sources,
              st.tracks, st.labels, st.triangulated);
  EXPECT_GT(st.steps, 0u);
  EXPECT_GT(st.triangulated, 10u);
  // A renderer over a collinear capture interpolates along it; the feature warp renders.
  const render::FeatureMesh mesh = render::FeatureMesh::From(*set);
  render::MemorySource source(c.camera->Clone());
  ASSERT_TRUE(testing::AddImages(c, &source).ok());
  auto r = render::NovelViewRenderer::Create(source, nullptr, {}, &mesh);
  ASSERT_TRUE(r.ok());
  image::Image out;
  render::RenderInfo info;
  const geom::SE3d mid = geom::SE3d::Translation({0.04, 0, 0}) * c.images[3].T_world_camera;
  ASSERT_TRUE((*r)->Render({c.camera.get(), mid}, render::Method::kFeature, &out, &info).ok());
  EXPECT_TRUE(info.degenerate);
  EXPECT_GT(info.covered_fraction, 0.4);
}

TEST(FeatureStability, ImagesAtOnePlaceTexturelessImagesAndTwoImages) {
  const testing::TruthCapture c =
      testing::RenderRows("gallery.yaml", 2, 1, 0.08, 0.0, 128, 1.2, 1.5);
  // Both images at one place (a cart that stood still): one vertex on the plane; the second
  // image is still reached from the first.
  std::vector<FeatureImage> same = c.images;
  same[1].plane_position = same[0].plane_position;
  GlobalizeOptions one_source;
  one_source.min_images = 2;
  GlobalizeStats at_one;
  auto a = Globalize(*c.camera, same, testing::LoaderOf(c), one_source, &at_one);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(at_one.sources, 1u);
  EXPECT_GT(at_one.steps, 0u);
  // Textureless (black) images: no corners, no features, no error.
  const ImageLoader black = [&](std::size_t) -> Result<image::Image> {
    return image::Image(c.camera->width(), c.camera->height(), image::PixelFormat::kGray8);
  };
  GlobalizeStats st;
  auto b = Globalize(*c.camera, c.images, black, {}, &st);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(st.detected, 0u);
  EXPECT_TRUE(b->features.empty());
  // Two images: propagation across one edge.
  GlobalizeOptions o;
  o.source_spacing_m = 0;
  o.min_images = 2;
  auto two = Globalize(*c.camera, c.images, testing::LoaderOf(c), o, &st);
  ASSERT_TRUE(two.ok());
  EXPECT_GT(st.steps, 0u);
  // An image of the wrong size is refused by name, not read out of bounds.
  const ImageLoader small = [](std::size_t) -> Result<image::Image> {
    return image::Image(16, 16, image::PixelFormat::kGray8);
  };
  auto bad = Globalize(*c.camera, c.images, small, {});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("16 x 16"), std::string::npos) << bad.status().message();
}

TEST(FeatureStability, AViewWithoutFeaturesFallsBackToTheFill) {
  const testing::TruthCapture c =
      testing::RenderRows("gallery.yaml", 3, 2, 0.1, 0.1, 128, 1.2, 1.5);
  render::MemorySource source(c.camera->Clone());
  ASSERT_TRUE(testing::AddImages(c, &source).ok());
  const render::FeatureMesh empty = render::FeatureMesh::From(FeatureSet{});
  auto r = render::NovelViewRenderer::Create(source, nullptr, {}, &empty);
  ASSERT_TRUE(r.ok());
  image::Image out;
  render::RenderInfo info;
  const geom::SE3d mid = geom::SE3d::Translation({0.05, 0.05, 0}) * c.images[0].T_world_camera;
  ASSERT_TRUE((*r)->Render({c.camera.get(), mid}, render::Method::kFeature, &out, &info).ok());
  // No feature anywhere: the fill vertices are at infinity, a rotation-only warp.
  EXPECT_EQ(info.feature[0].feature_vertices, 0);
  EXPECT_GT(info.feature[0].fill_vertices, 10);
  EXPECT_GT(info.covered_fraction, 0.5);
}

}  // namespace
}  // namespace soi::features
