#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "soi/common/scene/scene.hpp"

namespace soi::scene {
namespace {

using ::testing::HasSubstr;

const std::string kDir = std::string(SOI_TEST_DATA_DIR) + "/scenes/";

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The L-hall text with one line replaced, for validation cases.
std::string Edited(const std::string& from, const std::string& to) {
  std::string text = ReadText(kDir + "l_hall.yaml");
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(SceneLoad, EveryFieldOfTheTestScene) {
  const auto loaded = LoadScene(kDir + "l_hall.yaml");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  const Scene& s = *loaded;
  EXPECT_EQ(s.name, "l-hall");
  ASSERT_EQ(s.materials.size(), 5u);
  const Material* brick = s.FindMaterial("brick");
  ASSERT_NE(brick, nullptr);
  ASSERT_EQ(brick->texture.size(), 2u);
  EXPECT_EQ(brick->texture[0].kind, TextureKind::kBricks);
  EXPECT_DOUBLE_EQ(brick->texture[0].mortar, 0.012);
  EXPECT_EQ(brick->texture[1].kind, TextureKind::kFbm);
  EXPECT_EQ(brick->texture[1].octaves, 5);
  EXPECT_DOUBLE_EQ(brick->texture[1].lacunarity, 2.1);
  EXPECT_DOUBLE_EQ(brick->texture[1].gain, 0.45);
  EXPECT_DOUBLE_EQ(brick->texture[1].weight, 0.3);
  EXPECT_EQ(brick->texture[1].seed, 7u);
  const Material* oak = s.FindMaterial("oak");
  ASSERT_EQ(oak->texture.size(), 1u);
  EXPECT_EQ(oak->texture[0].kind, TextureKind::kWoodStripes);
  EXPECT_DOUBLE_EQ(oak->specular.exponent, 30);
  EXPECT_DOUBLE_EQ(oak->specular.strength, 0.2);
  EXPECT_DOUBLE_EQ(s.FindMaterial("mirror")->mirror, 0.92);
  EXPECT_EQ(s.FindMaterial("tiles")->texture[1].kind, TextureKind::kNoise);

  ASSERT_EQ(s.rooms.size(), 2u);
  EXPECT_EQ(s.rooms[0].name, "hall");
  EXPECT_EQ(s.rooms[0].floor.size(), 6u);
  EXPECT_EQ(s.rooms[0].floor[3], Vec2d(2, 2));
  EXPECT_DOUBLE_EQ(s.rooms[0].wall_height, 2.6);
  EXPECT_EQ(s.rooms[0].wall_material, "brick");
  EXPECT_EQ(s.rooms[0].floor_material, "tiles");
  EXPECT_EQ(s.rooms[1].ceiling_material, "plaster");
  ASSERT_EQ(s.rooms[0].doorways.size(), 1u);
  EXPECT_EQ(s.rooms[0].doorways[0].wall, 2u);
  EXPECT_DOUBLE_EQ(s.rooms[0].doorways[0].offset, 1.5);
  EXPECT_DOUBLE_EQ(s.rooms[0].doorways[0].width, 1.0);
  EXPECT_DOUBLE_EQ(s.rooms[0].doorways[0].height, 2.1);

  ASSERT_EQ(s.fiducials.size(), 3u);
  EXPECT_EQ(s.fiducials[1].id, 7);
  EXPECT_EQ(s.fiducials[1].family, TagFamily::kTag36h11);
  EXPECT_DOUBLE_EQ(s.fiducials[1].size, 0.2);
  EXPECT_TRUE(s.fiducials[1].normal().isApprox(Vec3d(-1, 0, 0), 1e-12));
  // Tag x axis: to the right of a viewer facing the tag (who looks along +x at the wall).
  EXPECT_TRUE(s.fiducials[1].pose.rotate(Vec3d::UnitX()).isApprox(Vec3d(0, -1, 0), 1e-12));
  EXPECT_TRUE(s.fiducials[1].pose.rotate(Vec3d::UnitY()).isApprox(Vec3d(0, 0, 1), 1e-12));
  EXPECT_EQ(s.fiducials[0].mount, Mount::kWall);
  EXPECT_EQ(s.fiducials[2].mount, Mount::kFree);
  EXPECT_TRUE(s.fiducials[2].normal().isApprox(Vec3d(0, 0, -1), 1e-12));

  ASSERT_EQ(s.objects.size(), 4u);
  EXPECT_EQ(s.objects[0].shape, Shape::kBox);
  EXPECT_TRUE(s.objects[0].pose.rotate(Vec3d::UnitX()).isApprox(Vec3d(0, 1, 0), 1e-12));
  EXPECT_EQ(s.objects[0].size, Vec3d(0.8, 0.6, 0.75));
  EXPECT_EQ(s.objects[1].shape, Shape::kSphere);
  EXPECT_DOUBLE_EQ(s.objects[1].radius, 0.3);
  EXPECT_EQ(s.objects[2].shape, Shape::kCylinder);
  EXPECT_TRUE(s.objects[2].close_up);
  EXPECT_FALSE(s.objects[2].obstacle);
  EXPECT_DOUBLE_EQ(s.objects[2].height, 0.3);
  EXPECT_EQ(s.objects[3].shape, Shape::kMesh);
  EXPECT_EQ(s.objects[3].vertices.size(), 4u);
  EXPECT_EQ(s.objects[3].faces[3], (std::array<int, 3>{1, 2, 3}));

  EXPECT_DOUBLE_EQ(s.lighting.ambient_intensity, 0.15);
  ASSERT_EQ(s.lighting.lights.size(), 2u);
  EXPECT_EQ(s.lighting.lights[1].kind, LightKind::kArea);
  EXPECT_EQ(s.lighting.lights[1].size, geom::Vec2d(1.0, 0.5));
  EXPECT_DOUBLE_EQ(s.lighting.lights[0].intensity, 40);

  ASSERT_TRUE(s.proxy.has_value());
  EXPECT_GT(s.proxy->triangles.size(), 12u + 2u);
  // The proxy is offset 2 cm in x from truth, on purpose.
  double min_x = INFINITY;
  for (const auto& v : s.proxy->vertices) min_x = std::min(min_x, v.x());
  EXPECT_DOUBLE_EQ(min_x, 0.02);

  EXPECT_DOUBLE_EQ(s.walkable.margin, 0.25);
  ASSERT_TRUE(s.walk_path.has_value());
  EXPECT_EQ(s.walk_path->points.size(), 5u);
  EXPECT_DOUBLE_EQ(s.walk_path->speed, 0.25);

  EXPECT_FALSE(s.capabilities.dynamic);
  EXPECT_TRUE(s.capabilities.has_proxy);
  EXPECT_TRUE(s.capabilities.close_up_objects);
  EXPECT_EQ(s.capabilities.fiducials, FiducialKind::kTag36h11);
  EXPECT_EQ(s.locations.at("rooms[0].walls.height").line, 26);
}

TEST(SceneLoad, MinimalSceneDefaults) {
  const auto s = LoadScene(kDir + "minimal.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->name, "minimal");
  EXPECT_EQ(s->rooms[0].name, "room0");
  EXPECT_FALSE(s->proxy.has_value());
  EXPECT_EQ(s->capabilities.fiducials, FiducialKind::kNone);
  EXPECT_FALSE(s->capabilities.has_proxy);
  const FloorPlan plan(*s);
  EXPECT_NEAR(plan.EnvironmentDiagonal(), std::sqrt(16 + 9 + 2.5 * 2.5), 1e-12);
  EXPECT_EQ(plan.Bounds().min(), Vec3d(0, 0, 0));
}

TEST(SceneLoad, FieldErrorsNameFileLineAndField) {
  const auto s = ParseScene(
      Edited("walls: {height: 2.6, material: brick}", "walls: {height: abc, material: brick}"),
      "l_hall.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().message(),
            "l_hall.yaml:26:21: rooms[0].walls.height: expected a number in metres > 0, got 'abc'");

  const auto typo = ParseScene(Edited("floor_material: tiles", "flor_material: tiles"), "f.yaml");
  EXPECT_THAT(typo.status().message(),
              HasSubstr("f.yaml:27:5: rooms[0].flor_material: unknown key 'flor_material' (did "
                        "you mean 'floor_material'?)"));
  EXPECT_THAT(typo.status().message(),
              HasSubstr("f.yaml:24:5: rooms[0].floor_material: missing required field"));

  const auto version = ParseScene(Edited("format_version: 1", "format_version: 9"), "v.yaml");
  EXPECT_EQ(version.status().code(), StatusCode::kUnsupported);
  EXPECT_THAT(version.status().message(), HasSubstr("v.yaml:3:17: format_version: unsupported"));

  const auto family = ParseScene(Edited("family: tag36h11, id: 0", "family: tag36h10, id: 0"), "t");
  EXPECT_THAT(family.status().message(),
              HasSubstr("fiducials[0].family: expected one of tag36h11 or tagStandard41h12, got "
                        "'tag36h10' (did you mean 'tag36h11'?)"));
  const auto missing = LoadScene(kDir + "none.yaml");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
}

TEST(SceneValidate, ErrorsNameFileLineAndField) {
  struct Case {
    std::string from, to, expected;
  };
  const Case cases[] = {
      {"[[0, 0], [6, 0], [6, 2], [2, 2], [2, 5], [0, 5]]",
       "[[0, 0], [0, 5], [2, 5], [2, 2], [6, 2], [6, 0]]",
       "l.yaml:25:12: rooms[0].floor: floor polygon is clockwise"},
      {"[[2, 2], [6, 2], [6, 5], [2, 5]]", "[[2, 2], [6, 5], [6, 2], [2, 5]]",
       "l.yaml:32:12: rooms[1].floor: floor polygon is not simple: edges 0 and 2 cross"},
      {"[[2, 2], [6, 2], [6, 5], [2, 5]]", "[[2, 2], [6, 2], [6, 2], [2, 5]]",
       "rooms[1].floor: floor polygon is not simple: vertices 1 and 2 coincide"},
      {"material: plaster}\n    floor_material: oak", "material: plastr}\n    floor_material: oak",
       "l.yaml:33:36: rooms[1].walls.material: unknown material 'plastr' (did you mean "
       "'plaster'?)"},
      {"id: 3,", "id: 7,", "fiducials[2].id: duplicate id 7 in family tag36h11"},
      {"position: [3, 0, 1.5]", "position: [3, 0.5, 1.5]",
       "l.yaml:37:41: fiducials[0].position: wall-mounted fiducial at (3, 0.5, 1.5) is not on a "
       "wall"},
      {"position: [1, 1, 2.5]", "position: [7, 1, 2.5]",
       "fiducials[2].position: free fiducial at (7, 1, 2.5) is not inside any room"},
      {"{wall: 2, offset: 1.5, width: 1.0", "{wall: 2, offset: 3.5, width: 1.0",
       "l.yaml:30:9: rooms[0].doorways[0]: doorway [3.5, 4.5] m runs past the end of wall 2"},
      {"[4, 1.2], [4, 3.0]", "[4, 1.2], [3, 2.0]",
       "l.yaml:67:46: walk_path.points[3]: (3, 2) is not in the walkable region"},
      {"  dynamic: false\n", "  dynamic: false\n  proxy: false\n",
       "capabilities.proxy: declares no proxy, but there is a proxy section"},
      {"size: 0.16}", "size: 0}", "fiducials[0].size: expected a number in metres > 0, got '0'"},
  };
  for (const Case& c : cases) {
    const auto s = ParseScene(Edited(c.from, c.to), "l.yaml");
    ASSERT_FALSE(s.ok()) << c.to;
    EXPECT_THAT(s.status().message(), HasSubstr(c.expected)) << c.to;
  }
}

TEST(ScenePlan, StaticVersusDynamicProxyVersusNone) {
  Capabilities static_proxy{false, true, false, FiducialKind::kTag36h11};
  const StagePlan a = PlanStages(static_proxy);
  EXPECT_EQ(a.decisions.size(), static_cast<std::size_t>(Stage::kCount));
  EXPECT_FALSE(a.Runs(Stage::kSpacetimeTetrahedra));
  EXPECT_TRUE(a.Runs(Stage::kProxyRegistration));
  EXPECT_TRUE(a.Runs(Stage::kGlobalizedFeatures));
  EXPECT_THAT(a.ToString(), HasSubstr("globalized features: runs (static scene)\n"));
  EXPECT_TRUE(a.NotImplemented().empty());
  EXPECT_TRUE(StageImplemented(Stage::kGlobalizedFeatures));
  // A scene with close-up objects runs the close-ups (host/vdgm, soi close-up).
  Capabilities close_ups = static_proxy;
  close_ups.close_up_objects = true;
  const StagePlan with_close_ups = PlanStages(close_ups);
  EXPECT_TRUE(with_close_ups.Runs(Stage::kObjectCloseUps));
  EXPECT_THAT(with_close_ups.ToString(),
              HasSubstr("VDGM/VDTM object close-ups: runs (the scene has close-up objects)\n"));
  EXPECT_TRUE(with_close_ups.NotImplemented().empty());
  EXPECT_TRUE(StageImplemented(Stage::kObjectCloseUps));
  EXPECT_TRUE(StageImplemented(Stage::kBundleAdjustment));
  EXPECT_TRUE(a.Runs(Stage::kTracking));
  EXPECT_FALSE(a.Runs(Stage::kObjectCloseUps));
  EXPECT_THAT(a.ToString(), HasSubstr("spacetime tetrahedra: skipped, scene is static\n"));
  EXPECT_THAT(a.ToString(),
              HasSubstr("VDGM/VDTM object close-ups: skipped, scene has no close-up objects"));

  Capabilities dynamic_none{true, false, true, FiducialKind::kNone};
  const StagePlan b = PlanStages(dynamic_none);
  EXPECT_TRUE(b.Runs(Stage::kSpacetimeTetrahedra));  // host/spacetime, soi spacetime
  EXPECT_TRUE(StageImplemented(Stage::kSpacetimeTetrahedra));
  EXPECT_FALSE(b.Runs(Stage::kProxyRegistration));
  EXPECT_FALSE(b.Runs(Stage::kGlobalizedFeatures));
  EXPECT_FALSE(b.Runs(Stage::kBundleAdjustment));
  EXPECT_FALSE(b.Runs(Stage::kCalibration));
  EXPECT_FALSE(b.Runs(Stage::kCompression));
  EXPECT_FALSE(b.Runs(Stage::kReconstruction));
  EXPECT_TRUE(b.Runs(Stage::kObjectCloseUps));
  EXPECT_TRUE(b.NotImplemented().empty());
  EXPECT_TRUE(b.Runs(Stage::kCapture));
  EXPECT_THAT(b.ToString(),
              HasSubstr("capture: runs (a dynamic scene is filmed by a rig of video cameras)\n"));
  std::vector<std::string> skipped;
  for (const auto& d : b.Skipped()) skipped.push_back(d.ToString());
  EXPECT_THAT(skipped, ::testing::Contains("proxy registration: skipped, scene is dynamic: filmed "
                                           "by a rig of still video cameras"));
  EXPECT_THAT(skipped, ::testing::Contains("calibration: skipped, scene is dynamic: spacetime "
                                           "tetrahedra need no calibration"));

  const Stage some[] = {Stage::kCompression, Stage::kProxyRegistration};
  const StagePlan c = PlanStages(dynamic_none, some);
  ASSERT_EQ(c.decisions.size(), 2u);
  EXPECT_TRUE(c.Running().empty());  // a dynamic scene has no sea to compress
  EXPECT_EQ(PlanStages(static_proxy, some).Running(),
            (std::vector<Stage>{Stage::kCompression, Stage::kProxyRegistration}));
  for (Stage st : AllStages()) EXPECT_EQ(StageFromName(StageName(st)), st);
  EXPECT_FALSE(StageFromName("teleportation").has_value());

  const auto scene = LoadScene(kDir + "l_hall.yaml");
  ASSERT_TRUE(scene.ok());
  EXPECT_TRUE(scene->Plan().Runs(Stage::kObjectCloseUps));  // its vase
  EXPECT_TRUE(
      scene->Plan().decisions[static_cast<std::size_t>(Stage::kObjectCloseUps)].implemented);
}

TEST(SceneFloor, VisibilityAndWalkableOnConcavePlan) {
  const auto scene = LoadScene(kDir + "l_hall.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const FloorPlan plan(*scene);
  // Doorway splits the shared wall y = 2 in both rooms: 2 rooms x 1 gap.
  EXPECT_EQ(plan.walls().size(), 6u + 4u + 2u);
  EXPECT_TRUE(plan.Visible({1, 0.5}, {5, 1}));
  EXPECT_FALSE(plan.Visible({1, 4}, {5, 1})) << "crosses the office wall x = 2";
  EXPECT_TRUE(plan.Visible({0, 4}, {4, 0})) << "grazes the reflex corner (2, 2)";
  EXPECT_FALSE(plan.Visible({1, 1}, {3, 3})) << "passes through the corner into the office";
  EXPECT_TRUE(plan.Visible({4, 1}, {4, 4})) << "through the doorway";
  EXPECT_FALSE(plan.Visible({3, 1}, {3, 4})) << "beside the doorway";
  EXPECT_TRUE(plan.Visible({5, 1}, {3, 0})) << "to a tag on the wall";
  EXPECT_FALSE(plan.Visible({3, 3}, {3, 0})) << "to a tag behind a wall";

  EXPECT_TRUE(plan.IsWalkable({1, 1}));
  EXPECT_FALSE(plan.IsWalkable({0.1, 1})) << "within the margin of a wall";
  EXPECT_TRUE(plan.IsWalkable({0.25, 1})) << "exactly at the margin";
  EXPECT_FALSE(plan.IsWalkable({1, 4})) << "under the table";
  EXPECT_FALSE(plan.IsWalkable({1.4, 4})) << "within the margin of the table";
  EXPECT_TRUE(plan.IsWalkable({4, 2})) << "in the doorway";
  EXPECT_FALSE(plan.IsWalkable({3, 2})) << "in the wall beside the doorway";
  EXPECT_FALSE(plan.IsWalkable({7, 1})) << "outside every room";
  EXPECT_EQ(plan.RoomAt({3, 3}), 1);
  EXPECT_EQ(plan.RoomAt({1, 3}), 0);
  EXPECT_NEAR(plan.EnvironmentDiagonal(), std::sqrt(36 + 25 + 2.6 * 2.6), 1e-12);
}

TEST(SceneFloor, ExplicitWalkableRegionWithHole) {
  const auto scene =
      ParseScene(Edited("walkable:\n  margin: 0.25\n",
                        "walkable:\n  outer: [[0.5, 0.5], [5.5, 0.5], [5.5, 1.5], [0.5, 1.5]]\n"
                        "  holes: [[[2, 0.8], [3, 0.8], [3, 1.2], [2, 1.2]]]\n"),
                 "w.yaml");
  // The path leaves the explicit region, so this must fail validation...
  ASSERT_FALSE(scene.ok());
  EXPECT_THAT(scene.status().message(), HasSubstr("walk_path.points[3]"));
  // ... and without the path the region answers as declared.
  std::string text = ReadText(kDir + "l_hall.yaml");
  text = text.substr(0, text.find("walkable:")) +
         "walkable:\n  outer: [[0.5, 0.5], [5.5, 0.5], [5.5, 1.5], [0.5, 1.5]]\n"
         "  holes: [[[2, 0.8], [3, 0.8], [3, 1.2], [2, 1.2]]]\n";
  const auto ok = ParseScene(text, "w.yaml");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  const FloorPlan plan(*ok);
  EXPECT_TRUE(plan.IsWalkable({1, 1}));
  EXPECT_FALSE(plan.IsWalkable({2.5, 1}));
  EXPECT_TRUE(plan.IsWalkable({2, 1})) << "hole boundary belongs to the region";
  EXPECT_FALSE(plan.IsWalkable({1, 2}));
}

}  // namespace
}  // namespace soi::scene

namespace soi::scene {
namespace {

TEST(SceneLoad, MeshFromObjFileRelativeToScene) {
  const auto s = LoadScene(kDir + "mesh_file.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const Object& step = s->objects[0];
  EXPECT_EQ(step.vertices.size(), 5u);
  ASSERT_EQ(step.faces.size(), 3u) << "the quad is fanned into two triangles";
  EXPECT_EQ(step.faces[0], (std::array<int, 3>{3, 2, 1}));
  EXPECT_EQ(step.faces[2], (std::array<int, 3>{0, 1, 4}));

  const std::string text = ReadText(kDir + "mesh_file.yaml");
  const auto untrusted = ParseScene(text, kDir + "mesh_file.yaml", false);
  EXPECT_THAT(untrusted.status().message(),
              HasSubstr("mesh_file.yaml:11:58: objects[0].file: mesh files are not read"));
  std::string missing = text;
  missing.replace(missing.find("step.obj"), 8, "none.obj");
  EXPECT_THAT(ParseScene(missing, kDir + "mesh_file.yaml").status().message(),
              HasSubstr("objects[0].file: " + kDir + "meshes/none.obj: no such mesh file"));
}

}  // namespace
}  // namespace soi::scene
