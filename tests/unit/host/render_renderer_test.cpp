// NovelViewRenderer on images the simulator renders of the gallery: a render at a captured
// viewpoint reproduces that image, weights are barycentric, views and sources behave.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render_test_cameras.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/render/views.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::render {
namespace {

using testing::Omni;

struct Gallery {
  scene::Scene scene;
  std::unique_ptr<sim::SceneRenderer> sim;
  std::unique_ptr<camera::CameraModel> camera = Omni(128);
  std::optional<ProxyGeometry> proxy;

  Gallery() {
    auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    scene = std::move(s.value());
    auto r = sim::SceneRenderer::Create(scene);
    EXPECT_TRUE(r.ok());
    sim = std::move(r.value());
    auto p = ProxyGeometry::Build(*scene.proxy);
    EXPECT_TRUE(p.ok()) << p.status().ToString();
    proxy = std::move(p.value());
  }
  std::shared_ptr<const image::Image> Shoot(const camera::CameraModel& cam,
                                            const geom::SE3d& T) const {
    sim::RenderOptions o;
    o.threads = 2;
    sim::RenderedFrame f;
    EXPECT_TRUE(sim->Render(cam, T, o, &f).ok());
    return std::make_shared<const image::Image>(std::move(f.rgb));
  }
  // A 3 x 3 grid of captures, 10 cm apart, in the hall at eye height.
  std::unique_ptr<MemorySource> Captures() const {
    auto src = std::make_unique<MemorySource>(camera->Clone());
    nav::SampleId id = 0;
    for (int j = 0; j < 3; ++j) {
      for (int i = 0; i < 3; ++i) {
        const geom::SE3d T = geom::SE3d::Translation({4.0 + 0.1 * i, 2.0 + 0.1 * j, 1.6});
        EXPECT_TRUE(src->Add(id++, T, Shoot(*camera, T)).ok());
      }
    }
    return src;
  }
};

Gallery& G() {
  static Gallery g;
  return g;
}

TEST(Renderer, AtACapturedViewpointReproducesThatImage) {
  auto src = G().Captures();
  auto r = NovelViewRenderer::Create(*src, &*G().proxy);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const SourceNode node = src->nodes()[4];
  const std::shared_ptr<const image::Image> truth = src->Get(node.id);
  for (Method m : {Method::kNearest, Method::kBlend, Method::kProxy}) {
    image::Image out, mask;
    RenderInfo info;
    ASSERT_TRUE((*r)->Render({G().camera.get(), node.T_world_camera}, m, &out, &info, &mask).ok());
    EXPECT_EQ(info.location.kind, nav::LocateKind::kOnVertex) << MethodName(m);
    EXPECT_EQ(info.images_used, 1) << MethodName(m);
    EXPECT_EQ(info.ids[0], node.id);
    auto psnr = image::ComputePsnr(out, *truth, {.peak = 0, .mask = mask});
    ASSERT_TRUE(psnr.ok()) << psnr.status().ToString();
    EXPECT_GT(psnr->psnr, 40.0) << MethodName(m);
    EXPECT_GT(info.covered_fraction, 0.7);
  }
}

TEST(Renderer, WeightsAreBarycentricAndSumToOne) {
  auto src = G().Captures();
  auto r = NovelViewRenderer::Create(*src, &*G().proxy);
  ASSERT_TRUE(r.ok());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(4.0, 4.2);
  for (int k = 0; k < 200; ++k) {
    const geom::Vec2d q(u(rng), 2.0 + (u(rng) - 4.0));
    const nav::Location loc = (*r)->Locate(q);
    ASSERT_FALSE(loc.clamped);
    double sum = 0;
    geom::Vec2d p = geom::Vec2d::Zero();
    for (int i = 0; i < loc.size; ++i) {
      EXPECT_GE(loc.weights[i], 0.0);
      sum += loc.weights[i];
      p += loc.weights[i] * src->nodes()[loc.ids[i]].plane_position;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_NEAR((p - q).norm(), 0.0, 1e-9);  // the weights reproduce the viewpoint
  }
  auto small = Omni(32);
  image::Image out;
  RenderInfo info;
  ASSERT_TRUE((*r)->Render({small.get(), geom::SE3d::Translation({4.05, 2.13, 1.6})},
                           Method::kProxy, &out, &info)
                  .ok());
  EXPECT_EQ(info.images_used, 3);
  EXPECT_NEAR(info.weights[0] + info.weights[1] + info.weights[2], 1.0, 1e-12);
}

TEST(Renderer, MissingImagesGiveTheirWeightToTheOthers) {
  auto cam = Omni(32);
  MemorySource src(cam->Clone());
  auto img = std::make_shared<const image::Image>(32, 32, image::PixelFormat::kRgb8);
  ASSERT_TRUE(src.Add(0, geom::SE3d::Translation({0, 0, 1.6}), img).ok());
  ASSERT_TRUE(src.Add(1, geom::SE3d::Translation({1, 0, 1.6}), nullptr).ok());
  ASSERT_TRUE(src.Add(2, geom::SE3d::Translation({0, 1, 1.6}), nullptr).ok());
  EXPECT_FALSE(src.Add(2, geom::SE3d(), nullptr).ok());
  auto r = NovelViewRenderer::Create(src, nullptr);
  ASSERT_TRUE(r.ok());
  image::Image out;
  RenderInfo info;
  ASSERT_TRUE((*r)->Render({cam.get(), geom::SE3d::Translation({0.3, 0.3, 1.6})}, Method::kBlend,
                           &out, &info)
                  .ok());
  EXPECT_EQ(info.images_used, 1);
  EXPECT_EQ(info.images_missing, 2);
  EXPECT_DOUBLE_EQ(info.weights[0], 1.0);
  // Without a proxy the proxy method is refused with a reason.
  const Status s = (*r)->Render({cam.get(), geom::SE3d()}, Method::kProxy, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
}

TEST(Views, CylindricalRoundTripsAndPlanarLooksAlongTheHeading) {
  auto cyl = CylindricalCamera::Create(64, 16, -30, 30);
  ASSERT_TRUE(cyl.ok());
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 64; ++x) {
      camera::Ray ray;
      ASSERT_TRUE((*cyl)->Unproject({x, y}, &ray));
      Eigen::Vector2d px;
      ASSERT_TRUE((*cyl)->Project(ray.direction, &px));
      EXPECT_NEAR(px.x(), x, 1e-9);
      EXPECT_NEAR(px.y(), y, 1e-9);
    }
  }
  ViewSpec spec;
  spec.kind = ViewKind::kPlanar;
  spec.width = 33;
  spec.height = 33;
  auto pin = MakeViewCamera(spec, *Omni(32));
  ASSERT_TRUE(pin.ok());
  const geom::SE3d T = ViewPose(spec, {0, 0, 0}, M_PI / 2);
  camera::Ray ray;
  ASSERT_TRUE((*pin)->Unproject({16, 16}, &ray));
  const geom::Vec3d d = T.rotate(ray.direction);
  EXPECT_NEAR(d.y(), 1.0, 1e-9);  // heading 90 degrees looks north
  spec.kind = ViewKind::kOmni;
  spec.width = 64;
  spec.height = 64;
  auto omni = MakeViewCamera(spec, *Omni(32));
  ASSERT_TRUE(omni.ok());
  EXPECT_EQ((*omni)->width(), 64);
  Eigen::Vector2d a, b;
  ASSERT_TRUE((*omni)->Project({1, 0.5, -0.7}, &a));
  ASSERT_TRUE(Omni(32)->Project({1, 0.5, -0.7}, &b));
  EXPECT_NEAR(a.x(), (b.x() + 0.5) * 2 - 0.5, 1e-9);
}

}  // namespace
}  // namespace soi::render
