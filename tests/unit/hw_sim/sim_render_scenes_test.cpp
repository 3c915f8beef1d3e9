// The built-in scenes load, validate, and have what the demo and the tests rely on.
#include <gtest/gtest.h>

#include <cstdio>
#include <set>

#include "soi/common/scene/scene.hpp"

namespace soi::scene {
namespace {

// Walkable area by sampling the walkable region on a 2 cm grid over the floor plan's bounds.
double WalkableArea(const Scene& s) {
  const FloorPlan plan(s);
  const auto box = plan.Bounds();
  constexpr double kStep = 0.02;
  std::size_t inside = 0;
  for (double y = box.min().y() + kStep / 2; y < box.max().y(); y += kStep) {
    for (double x = box.min().x() + kStep / 2; x < box.max().x(); x += kStep) {
      inside += plan.IsWalkable({x, y}) ? 1 : 0;
    }
  }
  return static_cast<double>(inside) * kStep * kStep;
}

double FloorArea(const Scene& s) {
  double a = 0;
  for (const auto& r : s.rooms) a += SignedArea(r.floor);
  return a;
}

Scene Load(const char* name) {
  auto s = LoadScene(std::string(SOI_SCENES_DIR) + "/" + name);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? std::move(s.value()) : Scene{};
}

// Wall tags below eye height, facing into a room (a point just in front of them is in a room).
void ExpectTagsUsable(const Scene& s) {
  const FloorPlan plan(s);
  for (const auto& f : s.fiducials) {
    const Vec3d p = f.pose.translation();
    EXPECT_GE(p.z(), 0.6) << "tag " << f.id;
    EXPECT_LE(p.z(), 1.2) << "tag " << f.id;
    EXPECT_NEAR(f.normal().z(), 0.0, 1e-9) << "tag " << f.id;
    const Vec3d front = p + 0.05 * f.normal();
    EXPECT_GE(plan.RoomAt({front.x(), front.y()}), 0)
        << "tag " << f.id << " faces out of the rooms";
  }
}

TEST(SimRenderScenes, GalleryIsValidAndHasWhatTheDemoNeeds) {
  const Scene s = Load("gallery.yaml");
  ASSERT_TRUE(ValidateScene(s).ok()) << ValidateScene(s).ToString();
  const double walkable = WalkableArea(s);
  std::printf("gallery: %zu rooms, floor %.1f m2, walkable %.1f m2, %zu fiducials, %zu objects\n",
              s.rooms.size(), FloorArea(s), walkable, s.fiducials.size(), s.objects.size());
  EXPECT_GE(s.rooms.size(), 3u);
  EXPECT_GT(walkable, 35.0);
  EXPECT_LT(walkable, 50.0);
  EXPECT_GE(s.fiducials.size(), 16u);
  std::set<int> ids;
  for (const auto& f : s.fiducials) {
    EXPECT_EQ(f.family, TagFamily::kTag36h11);
    ids.insert(f.id);
  }
  EXPECT_EQ(ids.size(), s.fiducials.size());
  ExpectTagsUsable(s);
  // View-dependent surfaces and occluders.
  bool specular = false, mirror = false;
  for (const auto& o : s.objects) {
    const Material* m = s.FindMaterial(o.material);
    ASSERT_NE(m, nullptr);
    specular |= m->specular.strength > 0.5 && m->specular.exponent >= 100;
    mirror |= m->mirror > 0.5;
  }
  EXPECT_TRUE(specular);
  EXPECT_TRUE(mirror);
  EXPECT_GE(FloorPlan(s).obstacles().size(), 3u);
  // Texture detail at several scales: layers spanning more than two decades of scale.
  double smallest = 1e9, largest = 0;
  for (const auto& m : s.materials) {
    for (const auto& l : m.texture) {
      smallest = std::min(smallest, l.scale);
      largest = std::max(largest, l.scale);
    }
  }
  EXPECT_GT(largest / smallest, 100.0);
  ASSERT_TRUE(s.proxy.has_value());
  EXPECT_GT(s.proxy->triangles.size(), 20u);
  ASSERT_TRUE(s.walk_path.has_value());
  EXPECT_GE(s.walk_path->points.size(), 5u);
  // The floor plan is concave: its union is not its convex hull.
  std::vector<Vec2d> all;
  for (const auto& r : s.rooms) all.insert(all.end(), r.floor.begin(), r.floor.end());
  EXPECT_GT(SignedArea(ConvexHull(all)), FloorArea(s) + 1.0);
  // The walk path goes through every room.
  std::set<int> rooms_visited;
  const FloorPlan plan(s);
  for (const auto& p : s.walk_path->points) rooms_visited.insert(plan.RoomAt(p));
  EXPECT_EQ(rooms_visited.size(), s.rooms.size());
}

TEST(SimRenderScenes, OfficeIsValidAndSmall) {
  const Scene s = Load("office.yaml");
  ASSERT_TRUE(ValidateScene(s).ok()) << ValidateScene(s).ToString();
  const double walkable = WalkableArea(s);
  std::printf("office: %zu room, floor %.1f m2, walkable %.1f m2, %zu fiducials, %zu objects\n",
              s.rooms.size(), FloorArea(s), walkable, s.fiducials.size(), s.objects.size());
  EXPECT_EQ(s.rooms.size(), 1u);
  EXPECT_GE(s.fiducials.size(), 6u);
  EXPECT_GT(walkable, 3.0);
  ExpectTagsUsable(s);
}

}  // namespace
}  // namespace soi::scene
