// The renderer on stiff and degenerate input: viewers outside the capture hull, exactly on an
// edge or a vertex, duplicate capture positions, proxy rays grazing a wall, very thin triangles,
// collinear captures. Every frame must be finite (no crash, no NaN reaching pixels) and flagged.
#include <gtest/gtest.h>

#include <cmath>

#include "render_test_cameras.hpp"
#include "soi/host/render/renderer.hpp"

namespace soi::render {
namespace {

using testing::Omni;

// A closed box room [-5, 5]^2 x [0, 3] as the proxy.
scene::Proxy Room() {
  scene::Proxy p;
  for (int k = 0; k < 8; ++k)
    p.vertices.push_back({k & 1 ? 5.0 : -5.0, k & 2 ? 5.0 : -5.0, k & 4 ? 3.0 : 0.0});
  const int f[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                       {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& q : f) {
    p.triangles.push_back({q[0], q[1], q[2]});
    p.triangles.push_back({q[0], q[2], q[3]});
  }
  return p;
}

std::shared_ptr<const image::Image> Pattern(int size, int seed) {
  auto img = std::make_shared<image::Image>(size, size, image::PixelFormat::kRgb8);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      for (int c = 0; c < 3; ++c) {
        img->row(y)[3 * x + c] =
            static_cast<std::uint8_t>((x * 7 + y * 13 + seed * 31 + c * 50) & 255);
      }
    }
  }
  return img;
}

struct Rig {
  std::unique_ptr<camera::CameraModel> cam = Omni(32);
  MemorySource source{Omni(32)};
  ProxyGeometry proxy = ProxyGeometry::Build(Room()).value();
  std::unique_ptr<NovelViewRenderer> renderer;

  explicit Rig(const std::vector<geom::Vec2d>& at) {
    for (std::size_t k = 0; k < at.size(); ++k) {
      EXPECT_TRUE(source
                      .Add(k, geom::SE3d::Translation({at[k].x(), at[k].y(), 1.6}),
                           Pattern(32, static_cast<int>(k)))
                      .ok());
    }
    auto r = NovelViewRenderer::Create(source, &proxy);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    renderer = std::move(r.value());
  }
  RenderInfo RenderAt(const geom::Vec3d& p, Method m = Method::kProxy) {
    image::Image out;
    RenderInfo info;
    const Status s = renderer->Render({cam.get(), geom::SE3d::Translation(p)}, m, &out, &info);
    EXPECT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(out.width(), 32);
    double sum = 0;
    for (int k = 0; k < info.images_used; ++k) {
      EXPECT_TRUE(std::isfinite(info.weights[k]));
      sum += info.weights[k];
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    return info;
  }
};

const std::vector<geom::Vec2d> kSquare = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};

TEST(RenderStability, OutsideTheHullIsClampedAndFlagged) {
  Rig rig(kSquare);
  for (const geom::Vec3d& p : {geom::Vec3d(3, 0.5, 1.6), geom::Vec3d(-2, -2, 1.6),
                               geom::Vec3d(1e6, 1e6, 1.6), geom::Vec3d(0.5, -1e-9, 1.6)}) {
    for (Method m : {Method::kNearest, Method::kBlend, Method::kProxy}) {
      const RenderInfo info = rig.RenderAt(p, m);
      EXPECT_TRUE(info.outside_hull) << p.transpose();
      EXPECT_GT(info.clamp_distance, 0.0);
    }
  }
  EXPECT_FALSE(rig.RenderAt({0.5, 0.4, 1.6}).outside_hull);
}

TEST(RenderStability, ExactlyOnAnEdgeOrAVertex) {
  Rig rig(kSquare);
  const RenderInfo edge = rig.RenderAt({0.5, 0, 1.6});
  EXPECT_EQ(edge.location.kind, nav::LocateKind::kOnEdge);
  EXPECT_EQ(edge.images_used, 2);
  EXPECT_FALSE(edge.outside_hull);
  const RenderInfo vertex = rig.RenderAt({1, 1, 1.6});
  EXPECT_EQ(vertex.location.kind, nav::LocateKind::kOnVertex);
  EXPECT_EQ(vertex.images_used, 1);
  EXPECT_DOUBLE_EQ(vertex.weights[0], 1.0);
}

TEST(RenderStability, DuplicateCapturePositions) {
  Rig rig({{0, 0}, {0, 0}, {1, 0}, {0, 1}, {1, 0}});
  const RenderInfo info = rig.RenderAt({0.2, 0.2, 1.6});
  EXPECT_EQ(info.images_used, 3);
  EXPECT_EQ(rig.RenderAt({0, 0, 1.6}).images_used, 1);
}

TEST(RenderStability, VeryThinTrianglesAndCollinearCaptures) {
  Rig thin({{0, 0}, {1, 0}, {0.5, 1e-9}});
  const RenderInfo info = thin.RenderAt({0.5, 0.3e-9, 1.6});
  EXPECT_GE(info.images_used, 2);
  Rig line({{0, 0}, {1, 0}, {2, 0}});
  const RenderInfo on_line = line.RenderAt({0.5, 0.5, 1.6});
  EXPECT_TRUE(on_line.degenerate);
  EXPECT_TRUE(on_line.outside_hull);
  Rig single({{0, 0}});
  EXPECT_TRUE(single.RenderAt({3, 3, 1.6}).degenerate);
}

TEST(RenderStability, ProxyRaysGrazingAWallStayFinite) {
  const ProxyGeometry proxy = ProxyGeometry::Build(Room()).value();
  auto cam = Omni(64);
  // Centres of projection on the wall plane (x = 5), a hair inside and outside, and on an edge.
  for (const geom::Vec3d& c :
       {geom::Vec3d(5, 0, 1.6), geom::Vec3d(5 - 1e-7, 0, 1.6), geom::Vec3d(5 + 1e-7, 0, 1.6),
        geom::Vec3d(5, 5, 3), geom::Vec3d(4.999, 4.999, 2.999)}) {
    const WarpField f = ComputeWarpField(proxy, {cam.get(), geom::SE3d::Translation(c)},
                                         {cam.get(), geom::SE3d::Translation({0, 0, 1.6})}, {});
    for (std::size_t i = 0; i < f.map_x.size(); ++i) {
      const float x = f.map_x[i], y = f.map_y[i];
      ASSERT_EQ(std::isnan(x), std::isnan(y));
      if (!std::isnan(x)) {
        ASSERT_TRUE(x >= -0.5f && x <= 63.5f && y >= -0.5f && y <= 63.5f) << x << " " << y;
      }
    }
    image::Image out;
    ApplyWarp(*Pattern(64, 1), f, out);
    EXPECT_EQ(out.width(), 64);
  }
}

TEST(RenderStability, BadOptionsAreRefusedWithTheField) {
  MemorySource src(Omni(16));
  ASSERT_TRUE(src.Add(0, geom::SE3d(), nullptr).ok());
  RendererOptions o;
  o.threads = 0;
  auto r = NovelViewRenderer::Create(src, nullptr, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("threads"), std::string::npos);
  o.threads = 1;
  o.warp.grid_step = 0;
  r = NovelViewRenderer::Create(src, nullptr, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("grid_step"), std::string::npos);
  MemorySource empty(Omni(16));
  EXPECT_FALSE(NovelViewRenderer::Create(empty, nullptr).ok());
  // Nothing in memory: a black frame and kUnavailable, not a crash.
  auto ok = NovelViewRenderer::Create(src, nullptr);
  ASSERT_TRUE(ok.ok());
  auto cam = Omni(16);
  image::Image out;
  EXPECT_EQ((*ok)->Render({cam.get(), geom::SE3d()}, Method::kBlend, &out).code(),
            StatusCode::kUnavailable);
}

}  // namespace
}  // namespace soi::render
