// Feature globalization on rendered gallery frames (truth scores only) and its file.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "features_truth.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/host/features/features_file.hpp"
#include "soi/host/render/renderer.hpp"

namespace soi::features {
namespace {

using testing::RenderRows;

// One capture for the suite: 3 rows of 9 images 8 cm apart, rows 15 cm apart, 256 px.
const testing::TruthCapture& Capture() {
  static const testing::TruthCapture c =
      RenderRows("gallery.yaml", 9, 3, 0.08, 0.15, 512, 1.2, 1.4);
  return c;
}

TEST(FeatureGlobalization, LabelsAreOneScenePointAndReachFurtherThanOnePath) {
  const auto& c = Capture();
  GlobalizeOptions o;
  o.source_spacing_m = 0.2;
  o.features_per_source = 300;
  GlobalizeStats st;
  auto set = Globalize(*c.camera, c.images, testing::LoaderOf(c), o, &st);
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  GlobalizeOptions single = o;
  single.merge = false;
  GlobalizeStats st1;
  auto alone = Globalize(*c.camera, c.images, testing::LoaderOf(c), single, &st1);
  ASSERT_TRUE(alone.ok());
  const testing::LabelScore score = testing::ScoreLabels(c, *set);
  std::printf(
      "globalized: %zu sources, %zu detected, %zu tracks, %zu observations, %zu pairs, "
      "%zu merges (%zu refused), %zu labels, %zu triangulated; precision %.4f (%zu/%zu)\n",
      st.sources, st.detected, st.tracks, st.observations, st.candidate_pairs, st.merges,
      st.refused_merges, st.labels, st.triangulated, score.precision(), score.correct,
      score.scored);
  const testing::LabelScore used = testing::ScoreLabels(c, *set, 2.0, /*triangulated_only=*/true);
  std::printf("precision of the triangulated (what the feature warp uses): %.4f (%zu/%zu)\n",
              used.precision(), used.correct, used.scored);
  {
    FeatureSet multi;
    for (const GlobalFeature& f : set->features) {
      if (f.tracks >= 2 && f.triangulated()) multi.features.push_back(f);
    }
    const testing::LabelScore m = testing::ScoreLabels(c, multi, 2.0, true);
    std::printf("precision of triangulated labels joined from 2+ tracks: %.4f (%zu/%zu)\n",
                m.precision(), m.correct, m.scored);
  }
  EXPECT_GT(st.merges, 0u);
  EXPECT_GT(st.triangulated, st.labels / 2);
  // Measured 0.92 (all labels) and 0.968 (triangulated); the goal, 0.99, is not met: what is
  // left are rigid virtual points (highlights on the bronze, reflections) that fit one 3-D point
  // as well as a surface point does (docs/features.md).
  EXPECT_GE(score.precision(), 0.90);
  EXPECT_GE(used.precision(), 0.93);
  const auto g = testing::PairsByDistance(c, *set, 0.1, 8);
  const auto s = testing::PairsByDistance(c, *alone, 0.1, 8, /*one_path=*/true);
  for (std::size_t k = 0; k < g.size(); ++k) {
    std::printf("  %.1f-%.1f m: globalized %.1f, single path %.1f per pair\n", 0.1 * k,
                0.1 * (k + 1), g[k], s[k]);
    EXPECT_GE(g[k], 1.3 * s[k]) << "band " << k;
  }
}

TEST(FeatureGlobalization, TriangulatedPointsLieOnTheSurfaces) {
  const auto& c = Capture();
  GlobalizeOptions o;
  o.source_spacing_m = 0.2;
  auto set = Globalize(*c.camera, c.images, testing::LoaderOf(c), o);
  ASSERT_TRUE(set.ok());
  std::vector<double> err;
  for (const GlobalFeature& f : set->features) {
    if (!f.triangulated()) continue;
    const Eigen::Vector3d X = testing::TruePoint(c, f.observations.front());
    if (X.allFinite()) err.push_back((X - f.point).norm());
  }
  ASSERT_GT(err.size(), 50u);
  std::sort(err.begin(), err.end());
  std::printf("triangulation error: median %.1f mm, p90 %.1f mm over %zu points\n",
              1e3 * err[err.size() / 2], 1e3 * err[err.size() * 9 / 10], err.size());
  // Depth along the ray is poorly conditioned over these short baselines (8-30 cm at 1-5 m);
  // the warp moves the source's own pixels, so it needs the direction more than the depth.
  EXPECT_LT(err[err.size() / 2], 0.08);
}

TEST(FeatureGlobalization, RefusesBadInputByName) {
  const auto& c = Capture();
  GlobalizeOptions o;
  o.klt_window = 4;
  auto r = Globalize(*c.camera, c.images, testing::LoaderOf(c), o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("klt_window"), std::string::npos);
  std::vector<FeatureImage> twice = {c.images[0], c.images[0]};
  r = Globalize(*c.camera, twice, testing::LoaderOf(c), {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("appears twice"), std::string::npos);
  const ImageLoader failing = [](std::size_t) -> Result<image::Image> {
    return IoError("frame 3: segment missing");
  };
  r = Globalize(*c.camera, c.images, failing, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("segment missing"), std::string::npos);
}

// The feature warp between the captures: with no proxy it beats blending, with the scene's proxy
// it stays with the proxy warp (it takes the proxy's field where the features confirm it).
TEST(FeatureWarp, RendersBetweenTheCapturesWithAndWithoutAProxy) {
  const auto& c = Capture();
  auto set = Globalize(*c.camera, c.images, testing::LoaderOf(c), {});
  ASSERT_TRUE(set.ok());
  const render::FeatureMesh mesh = render::FeatureMesh::From(*set);
  render::MemorySource source(c.camera->Clone());
  ASSERT_TRUE(testing::AddImages(c, &source).ok());
  auto proxy = render::ProxyGeometry::Build(*c.scene.proxy);
  ASSERT_TRUE(proxy.ok());
  auto with_proxy = render::NovelViewRenderer::Create(source, &*proxy, {}, &mesh);
  auto without = render::NovelViewRenderer::Create(source, nullptr, {}, &mesh);
  ASSERT_TRUE(with_proxy.ok() && without.ok());
  auto sim = sim::SceneRenderer::Create(c.scene);
  ASSERT_TRUE(sim.ok());
  const sim::CartGeometry g;
  double blend = 0, proxy_db = 0, feature_alone = 0, feature_hybrid = 0;
  int n = 0;
  for (const geom::Vec2d& at :
       {geom::Vec2d(1.36, 1.45), geom::Vec2d(1.52, 1.62), geom::Vec2d(1.70, 1.50)}) {
    const geom::SE3d T = sim::CameraPoseOf(g, {at.x(), at.y(), 0.0});
    sim::RenderOptions ro;
    ro.threads = 2;
    sim::RenderedFrame truth;
    ASSERT_TRUE((*sim)->Render(*c.camera, T, ro, &truth).ok());
    const render::View view{c.camera.get(), T};
    image::Image out[4], cover[4];
    render::RenderInfo info;
    ASSERT_TRUE((*without)->Render(view, render::Method::kBlend, &out[0], nullptr, &cover[0]).ok());
    ASSERT_TRUE(
        (*with_proxy)->Render(view, render::Method::kProxy, &out[1], nullptr, &cover[1]).ok());
    ASSERT_TRUE((*without)->Render(view, render::Method::kFeature, &out[2], &info, &cover[2]).ok());
    EXPECT_GT(info.feature[0].feature_vertices, 100);
    EXPECT_GT(info.covered_fraction, 0.5);
    ASSERT_TRUE(
        (*with_proxy)->Render(view, render::Method::kFeature, &out[3], nullptr, &cover[3]).ok());
    image::Image mask = cover[0].Clone();
    for (int y = 0; y < mask.height(); ++y) {
      for (int x = 0; x < mask.width(); ++x) {
        bool all = true;
        for (int m = 0; m < 4; ++m) all = all && cover[m].row(y)[x] != 0;
        mask.row(y)[x] = all ? 255 : 0;
      }
    }
    double db[4];
    for (int m = 0; m < 4; ++m) {
      auto p = image::ComputePsnr(out[m], truth.rgb, {.peak = 0, .mask = mask});
      ASSERT_TRUE(p.ok());
      db[m] = p->psnr;
    }
    blend += db[0];
    proxy_db += db[1];
    feature_alone += db[2];
    feature_hybrid += db[3];
    ++n;
  }
  std::printf(
      "mean PSNR over %d views: blend %.2f, proxy %.2f, feature (no proxy) %.2f, feature "
      "(with the proxy) %.2f dB\n",
      n, blend / n, proxy_db / n, feature_alone / n, feature_hybrid / n);
  EXPECT_GT(feature_alone / n, blend / n + 2.0);
  EXPECT_GT(feature_hybrid / n, proxy_db / n - 0.5);
}

FeaturesFile SmallFile() {
  FeaturesFile f;
  f.images = {{0, 100}, {1, 101}, {2, 102}};
  GlobalFeature a;
  a.observations = {{0, 10.5f, 20.25f}, {2, 11.f, 21.f}};
  a.point = {1, 2, 3};
  a.residual_px = 0.25f;
  a.tracks = 3;
  a.source = 2;
  GlobalFeature b;
  b.observations = {{1, 5.f, 6.f}, {2, 7.f, 8.f}};
  f.set.features = {a, b};
  return f;
}

TEST(FeaturesFile, RoundTripsAndNamesTheByteOfDamage) {
  const FeaturesFile f = SmallFile();
  const std::vector<std::uint8_t> bytes = EncodeFeatures(f);
  auto back = DecodeFeatures(bytes);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->set.features.size(), 2u);
  EXPECT_EQ(back->images[2].frame_number, 102u);
  EXPECT_EQ(back->set.features[0].point, f.set.features[0].point);
  EXPECT_FALSE(back->set.features[1].triangulated());
  EXPECT_EQ(back->set.features[1].observations[1].y, 8.f);
  EXPECT_EQ(back->set.features[0].source, 2);

  std::vector<std::uint8_t> bad = bytes;
  bad[3] = 'X';
  auto r = DecodeFeatures(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("byte 0"), std::string::npos) << r.status().message();
  bad = bytes;
  bad[40] ^= 1;
  r = DecodeFeatures(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("CRC32C"), std::string::npos) << r.status().message();
  r = DecodeFeatures(std::span<const std::uint8_t>(bytes).first(10));
  ASSERT_FALSE(r.ok());

  // An observation naming an image the file does not list: named by feature and observation.
  FeaturesFile g = SmallFile();
  g.set.features[1].observations[1].image = 9;
  r = DecodeFeatures(EncodeFeatures(g));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("feature 1: observation 1 names image 9"), std::string::npos)
      << r.status().message();

  const auto path = std::filesystem::temp_directory_path() / "features-roundtrip.feat";
  ASSERT_TRUE(WriteFeatures(path, f).ok());
  auto read = ReadFeatures(path);
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(read->set.features[0].observations.size(), 2u);
  std::filesystem::remove(path);
  EXPECT_EQ(ReadFeatures(path).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace soi::features
