// The proxy warp against analytic projections of synthetic proxies.
#include <gtest/gtest.h>

#include <cmath>

#include "soi/common/camera/camera_model.hpp"
#include "soi/host/render/proxy_warp.hpp"

namespace soi::render {
namespace {

std::unique_ptr<camera::CameraModel> Pinhole(int w, int h, double f) {
  auto cam = camera::CreateCameraModel(
      {"pinhole_radtan",
       1,
       w,
       h,
       {{"fx", f}, {"fy", f}, {"cx", (w - 1) / 2.0}, {"cy", (h - 1) / 2.0}}});
  EXPECT_TRUE(cam.ok()) << cam.status().ToString();
  return std::move(cam.value());
}

// Camera z along world +y, x along world +x (y down = world -z).
geom::SE3d LookingNorth(const geom::Vec3d& at) {
  geom::Mat3d R;
  R << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return geom::SE3d(R, at);
}

// A square in the plane y = y0, facing -y, from x, z in [-s, s].
void AddWall(scene::Proxy* p, double y0, double x_min, double x_max, double s) {
  const int b = static_cast<int>(p->vertices.size());
  p->vertices.push_back({x_min, y0, -s});
  p->vertices.push_back({x_max, y0, -s});
  p->vertices.push_back({x_max, y0, s});
  p->vertices.push_back({x_min, y0, s});
  p->triangles.push_back({b, b + 1, b + 2});
  p->triangles.push_back({b, b + 2, b + 3});
}

// The analytic source pixel of target pixel (x, y) through planes y = y_of(x_world).
bool Analytic(const camera::CameraModel& cam, const View& t, const View& s, double plane_y, int x,
              int y, Eigen::Vector2d* px) {
  camera::Ray ray;
  if (!cam.Unproject({x, y}, &ray)) return false;
  const geom::Vec3d o = t.T_world_camera * ray.origin;
  const geom::Vec3d d = t.T_world_camera.rotate(ray.direction);
  const double lambda = (plane_y - o.y()) / d.y();
  const geom::Vec3d p = o + lambda * d;
  return cam.Project(s.T_world_camera.inverse() * p, px) && cam.InImage(*px);
}

TEST(ProxyWarp, PlaneMatchesAnalyticProjection) {
  scene::Proxy proxy;
  AddWall(&proxy, 5.0, -50, 50, 50);
  auto geom_or = ProxyGeometry::Build(proxy);
  ASSERT_TRUE(geom_or.ok()) << geom_or.status().ToString();
  auto cam = Pinhole(128, 128, 100);
  const View target{cam.get(), LookingNorth({0, 0, 0})};
  const View source{cam.get(), LookingNorth({0.4, 0.3, 0.2})};
  WarpOptions opt;
  const WarpField f = ComputeWarpField(*geom_or, target, source, opt);
  ASSERT_EQ(f.width, 128);
  ASSERT_EQ(f.height, 128);
  double max_err = 0;
  int compared = 0;
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 128; ++x) {
      Eigen::Vector2d px;
      const std::size_t i = static_cast<std::size_t>(y) * 128 + x;
      if (!Analytic(*cam, target, source, 5.0, x, y, &px)) continue;
      if (!f.valid(x, y)) continue;  // near the source's border the interpolation may drop out
      max_err = std::max(max_err, std::hypot(f.map_x[i] - px.x(), f.map_y[i] - px.y()));
      ++compared;
    }
  }
  EXPECT_GT(compared, 128 * 128 * 3 / 4);
  EXPECT_LT(max_err, 0.05);  // a homography is nearly affine over 8-pixel cells
  EXPECT_EQ(f.refined_pixels, 0u);
}

TEST(ProxyWarp, ProxyOffsetMovesThePlane) {
  scene::Proxy proxy;
  AddWall(&proxy, 5.0, -50, 50, 50);
  auto g = ProxyGeometry::Build(proxy);
  ASSERT_TRUE(g.ok());
  auto cam = Pinhole(64, 64, 50);
  const View target{cam.get(), LookingNorth({0, 0, 0})};
  const View source{cam.get(), LookingNorth({1.0, 0, 0})};
  WarpOptions opt;
  opt.proxy_offset = geom::SE3d::Translation({0, 2.0, 0});  // the wall at y = 7
  const WarpField f = ComputeWarpField(*g, target, source, opt);
  Eigen::Vector2d px;
  ASSERT_TRUE(Analytic(*cam, target, source, 7.0, 32, 32, &px));
  EXPECT_NEAR(f.map_x[32 * 64 + 32], px.x(), 0.05);
  EXPECT_NEAR(f.map_y[32 * 64 + 32], px.y(), 0.05);
}

TEST(ProxyWarp, SilhouetteCellsAreRefinedPerPixel) {
  // A near wall on the left half (x < 0) in front of a far wall: the edge column is a depth jump.
  scene::Proxy proxy;
  AddWall(&proxy, 2.0, -50, 0.013, 50);
  AddWall(&proxy, 8.0, -50, 50, 50);
  auto g = ProxyGeometry::Build(proxy);
  ASSERT_TRUE(g.ok());
  auto cam = Pinhole(128, 128, 100);
  const View target{cam.get(), LookingNorth({0, 0, 0})};
  const View source{cam.get(), LookingNorth({0.5, 0, 0})};
  const WarpField f = ComputeWarpField(*g, target, source, {});
  EXPECT_GT(f.refined_pixels, 0u);
  double max_err = 0;
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 128; ++x) {
      camera::Ray ray;
      ASSERT_TRUE(cam->Unproject({x, y}, &ray));
      const geom::Vec3d d = target.T_world_camera.rotate(ray.direction);
      const double near_x = d.x() * (2.0 / d.y());
      const double plane = near_x < 0.013 ? 2.0 : 8.0;
      Eigen::Vector2d px;
      if (!Analytic(*cam, target, source, plane, x, y, &px) || !f.valid(x, y)) continue;
      const std::size_t i = static_cast<std::size_t>(y) * 128 + x;
      max_err = std::max(max_err, std::hypot(f.map_x[i] - px.x(), f.map_y[i] - px.y()));
    }
  }
  EXPECT_LT(max_err, 0.05);  // no smear across the edge
}

TEST(ProxyWarp, ApplyWarpSamplesBilinearly) {
  image::Image src(4, 4, image::PixelFormat::kRgb8);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) {
      for (int c = 0; c < 3; ++c)
        src.row(y)[3 * x + c] = static_cast<std::uint8_t>(10 * x + 40 * y);
    }
  }
  WarpField f;
  f.width = 2;
  f.height = 1;
  f.map_x = {1.5f, std::nanf("")};
  f.map_y = {2.25f, 0.0f};
  image::Image out, mask;
  ApplyWarp(src, f, out, &mask);
  EXPECT_EQ(out.row(0)[0], 15 + 90);
  EXPECT_EQ(out.row(0)[3], 0);
  EXPECT_EQ(mask.row(0)[0], 255);
  EXPECT_EQ(mask.row(0)[1], 0);
}

TEST(ProxyWarp, BuildNamesTheBadTriangle) {
  scene::Proxy p;
  p.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  p.triangles = {{0, 1, 2}, {0, 1, 3}};
  auto g = ProxyGeometry::Build(p);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().ToString().find("triangle 1"), std::string::npos);
  p.triangles = {{0, 1, 2}, {0, 1, 1}};
  g = ProxyGeometry::Build(p);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().ToString().find("triangle 1 has zero area"), std::string::npos);
  EXPECT_FALSE(ProxyGeometry::Build(scene::Proxy{}).ok());
}

}  // namespace
}  // namespace soi::render
