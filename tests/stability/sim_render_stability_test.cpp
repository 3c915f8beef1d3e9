// The renderer on hard cases: rays grazing the mirror rim and the walls, a scene far from the
// origin (float ray casting, double distances), and doorways cut into shared walls.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::sim {
namespace {

using geom::SE3d;
using geom::Vec2d;
using geom::Vec3d;

// Two rooms sharing the wall x = ox + 3 with a doorway in it, offset by (ox, oy).
scene::Scene TwoRooms(double ox, double oy) {
  scene::Scene s;
  scene::Material a, b;
  a.name = "a";
  a.diffuse = {0.7, 0.2, 0.2};
  b.name = "b";
  b.diffuse = {0.2, 0.2, 0.7};
  s.materials = {a, b};
  scene::Room r1, r2;
  r1.name = "west";
  r1.floor = {{ox, oy}, {ox + 3, oy}, {ox + 3, oy + 3}, {ox, oy + 3}};
  r1.wall_material = r1.floor_material = r1.ceiling_material = "a";
  r1.doorways = {{1, 1.0, 1.0, 2.0}};  // y 1..2 on x = 3
  r2.name = "east";
  r2.floor = {{ox + 3, oy}, {ox + 6, oy}, {ox + 6, oy + 3}, {ox + 3, oy + 3}};
  r2.wall_material = r2.floor_material = r2.ceiling_material = "b";
  s.rooms = {r1, r2};
  scene::Light l;
  l.position = {ox + 1.5, oy + 1.5, 2.3};
  s.lighting.lights = {l};
  return s;
}

std::unique_ptr<camera::CameraModel> Camera(int size) {
  const double c = 0.5 * (size - 1);
  auto cam = camera::CreateCameraModel(
      {"paraboloid", 1, size, size, {{"focal_radius", 0.5 * size}, {"cx", c}, {"cy", c}}});
  EXPECT_TRUE(cam.ok());
  return std::move(cam.value());
}

// Every valid pixel of a camera inside closed rooms sees a surface, up to the horizon at the
// mirror rim; the shared wall shows each room its own side; the doorway shows the other room.
void CheckClosedAndSided(const scene::Scene& s, const Vec3d& at, double ox) {
  auto r = SceneRenderer::Create(s);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto cam = Camera(192);
  RenderedFrame f;
  ASSERT_TRUE((*r)->Render(*cam, SE3d::Translation(at), {}, &f).ok());
  int valid = 0, east_seen = 0;
  for (int y = 0; y < 192; ++y) {
    for (int x = 0; x < 192; ++x) {
      EXPECT_TRUE(std::isfinite(f.DepthAt(x, y)));
      if (!cam->IsValid(Vec2d(x, y))) continue;
      ++valid;
      const SurfaceId id = f.IdAt(x, y);
      ASSERT_NE(id.kind, SurfaceKind::kNone) << "a ray left the closed rooms at " << x << ", " << y;
      // The camera is in the west room: the shared wall is seen from the west side only.
      if (id.kind == SurfaceKind::kWall && id.index / kWallsPerRoom == 1) {
        EXPECT_NE(id.index % kWallsPerRoom, 3u) << "the east room's side of the shared wall";
      }
      if (id.kind == SurfaceKind::kFloor && id.index == 1) ++east_seen;
      // Depth agrees with the point the id names (walls and floors are planes).
      camera::Ray ray;
      ASSERT_TRUE(cam->Unproject(Vec2d(x, y), &ray));
      const Vec3d d = ray.direction.normalized();
      if (id.kind == SurfaceKind::kFloor) {
        EXPECT_NEAR(f.DepthAt(x, y), at.z() / -d.z(), 2e-6 * at.z() / -d.z());
      }
      if (id == SurfaceId::Wall(0, 1) && std::abs(d.x()) > 0.05) {
        const double t = (ox + 3 - at.x()) / d.x();
        EXPECT_NEAR(f.DepthAt(x, y), t, 2e-6 * t);
      }
    }
  }
  EXPECT_GT(valid, 25000);
  EXPECT_GT(east_seen, 20);  // through the doorway
}

TEST(SimRenderStability, ClosedRoomsNearTheOrigin) {
  CheckClosedAndSided(TwoRooms(0, 0), {1.4, 1.5, 1.6}, 0);
}

TEST(SimRenderStability, ClosedRoomsFarFromTheOrigin) {
  // 2 km out, float coordinates have ~0.1 mm steps; distances stay exact to 2e-6.
  CheckClosedAndSided(TwoRooms(2000, -1500), {2001.4, -1498.5, 1.6}, 2000);
}

TEST(SimRenderStability, RimRaysAreHorizontalAndHitWalls) {
  const scene::Scene s = TwoRooms(0, 0);
  auto r = SceneRenderer::Create(s);
  ASSERT_TRUE(r.ok());
  auto cam = Camera(256);
  RenderedFrame f;
  RenderOptions opt;
  opt.shade = false;
  ASSERT_TRUE((*r)->Render(*cam, SE3d::Translation({1.4, 1.5, 1.6}), opt, &f).ok());
  // Pixels just inside the rim look at the horizon: they must see walls at eye height.
  int rim = 0;
  for (double a = 0; a < 2 * M_PI; a += 0.01) {
    const Vec2d px(127.5 + 127.4 * std::cos(a), 127.5 + 127.4 * std::sin(a));
    const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
    if (!cam->IsValid(Vec2d(x, y))) continue;
    const SurfaceId id = f.IdAt(x, y);
    EXPECT_TRUE(id.kind == SurfaceKind::kWall || id.kind == SurfaceKind::kFloor) << x << ", " << y;
    ++rim;
  }
  EXPECT_GT(rim, 300);
}

}  // namespace
}  // namespace soi::sim
