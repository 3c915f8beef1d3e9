// Object motion in dynamic scenes: keys, hold, period, spin and parent chains evaluated at a
// scene time, the `motion` section of a scene file and what the validator says about it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "scene_motion_util.hpp"
#include "soi/common/scene/motion.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::scene {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;

geom::SE3d Yawed(const Vec3d& t, double yaw_deg) {
  return geom::SE3d::FromAngleAxis(Vec3d(0, 0, yaw_deg * kDeg), t);
}

// The rotation angle between two poses' orientations, radians.
double AngleBetween(const geom::SE3d& a, const geom::SE3d& b) {
  return a.rotation().angularDistance(b.rotation());
}

using testing::OneObject;

// A 6 x 6 m room centred on the origin; objects start on line 11.
std::string Dynamic(const std::string& objects, bool dynamic = true) {
  return std::string("format_version: 1\n") +
         (dynamic ? "capabilities: {dynamic: true}\n" : "capabilities: {dynamic: false}\n") +
         "materials:\n"
         "  white: {diffuse: [1, 1, 1]}\n"
         "rooms:\n"
         "  - floor: [[-3, -3], [3, -3], [3, 3], [-3, 3]]\n"
         "    walls: {height: 3, material: white}\n"
         "    floor_material: white\n"
         "    ceiling_material: white\n"
         "objects:\n" +
         objects;
}

// A box swaying on keys, for scenes that need something that moves.
const std::string kSwayingBox =
    "  - {name: box, shape: box, size: [0.2, 0.2, 0.2], material: white,\n"
    "     motion: {keys: [{t: 0, position: [0, 0, 0]}, {t: 1, position: [1, 0, 0]}]}}\n";

TEST(SceneMotion, KeysInterpolateBetweenAndHoldOutside) {
  Motion m;
  m.keys = {{0.0, Yawed({0, 0, 0}, 0)}, {2.0, Yawed({2, 0, 1}, 90)}, {4.0, Yawed({2, 2, 1}, 90)}};
  const Scene s = OneObject(m);
  auto at = [&](double t) { return ObjectPoseAt(s, 0, t); };
  // At the keys, exactly their poses.
  for (const PoseKey& k : m.keys) {
    EXPECT_TRUE(at(k.t).translation().isApprox(k.pose.translation(), 1e-15)) << k.t;
    EXPECT_NEAR(AngleBetween(at(k.t), k.pose), 0, 1e-12) << k.t;
  }
  // Midpoints: linear translation, slerp rotation.
  EXPECT_TRUE(at(1.0).translation().isApprox(Vec3d(1, 0, 0.5), 1e-15));
  EXPECT_NEAR(AngleBetween(at(1.0), Yawed(Vec3d::Zero(), 45)), 0, 1e-12);
  EXPECT_TRUE(at(0.5).translation().isApprox(Vec3d(0.5, 0, 0.25), 1e-15));
  EXPECT_NEAR(AngleBetween(at(0.5), Yawed(Vec3d::Zero(), 22.5)), 0, 1e-12);
  EXPECT_TRUE(at(3.0).translation().isApprox(Vec3d(2, 1, 1), 1e-15));
  // Held before the first and after the last key.
  EXPECT_EQ(at(-5).translation(), Vec3d(0, 0, 0));
  EXPECT_EQ(at(100).translation(), Vec3d(2, 2, 1));
  EXPECT_NEAR(AngleBetween(at(100), Yawed(Vec3d::Zero(), 90)), 0, 1e-12);
  EXPECT_TRUE(SceneMoves(s));
  EXPECT_EQ(MotionEnd(s), 4.0);
}

TEST(SceneMotion, NoKeysIsThePoseAndOneKeyHolds) {
  const geom::SE3d pose = Yawed({1, 2, 0}, 30);
  const Scene still = OneObject({}, pose);
  for (double t : {-1.0, 0.0, 7.5}) {
    const geom::SE3d p = ObjectPoseAt(still, 0, t);
    // Bit for bit: a still object is where the file put it.
    EXPECT_EQ(p.translation(), pose.translation());
    EXPECT_EQ(p.rotation().coeffs(), pose.rotation().coeffs());
  }
  EXPECT_FALSE(SceneMoves(still));
  EXPECT_EQ(MotionEnd(still), 0.0);
  Motion one;
  one.keys = {{3.0, Yawed({4, 0, 0}, 0)}};
  const Scene held = OneObject(one, pose);
  EXPECT_EQ(ObjectPoseAt(held, 0, 0).translation(), Vec3d(4, 0, 0));
  EXPECT_FALSE(SceneMoves(held));
}

TEST(SceneMotion, PeriodRepeatsAndLoopsBackWithoutASeam) {
  Motion m;
  m.keys = {{1.0, Yawed({0, 0, 0}, 0)}, {2.0, Yawed({1, 0, 0}, 60)}};
  m.period = 2.0;  // span 1 s, then 1 s back to the first key
  const Scene s = OneObject(m);
  auto x = [&](double t) { return ObjectPoseAt(s, 0, t).translation().x(); };
  EXPECT_DOUBLE_EQ(x(1.0), 0.0);
  EXPECT_DOUBLE_EQ(x(1.5), 0.5);
  EXPECT_DOUBLE_EQ(x(2.0), 1.0);
  EXPECT_DOUBLE_EQ(x(2.5), 0.5) << "on the way back to the first key";
  EXPECT_DOUBLE_EQ(x(3.0), 0.0);
  EXPECT_DOUBLE_EQ(x(3.5), 0.5);
  EXPECT_DOUBLE_EQ(x(0.5), 0.5) << "before the first key: the loop, measured from it";
  EXPECT_DOUBLE_EQ(x(-0.5), 0.5);
  EXPECT_DOUBLE_EQ(x(21.25), x(1.25));
  EXPECT_NEAR(AngleBetween(ObjectPoseAt(s, 0, 2.5), Yawed(Vec3d::Zero(), 30)), 0, 1e-12);
  // Seamless: both sides of the wrap and of the last key agree.
  for (double seam : {2.0, 3.0, 5.0}) {
    const geom::SE3d before = ObjectPoseAt(s, 0, seam - 1e-9);
    const geom::SE3d after = ObjectPoseAt(s, 0, seam + 1e-9);
    EXPECT_NEAR((before.translation() - after.translation()).norm(), 0, 1e-8) << seam;
    EXPECT_NEAR(AngleBetween(before, after), 0, 1e-8) << seam;
  }
  EXPECT_EQ(MotionEnd(s), std::numeric_limits<double>::infinity());
}

TEST(SceneMotion, SpinTurnsAboutTheObjectsOwnAxis) {
  Motion m;
  m.spin_axis = Vec3d::UnitX();  // object frame: yawed 90 degrees, so world +y
  m.spin_rate = 90 * kDeg;
  const geom::SE3d pose = Yawed({1, 2, 0}, 90);
  const Scene s = OneObject(m, pose);
  const geom::SE3d p = ObjectPoseAt(s, 0, 1.0);
  EXPECT_EQ(p.translation(), Vec3d(1, 2, 0)) << "about the object's origin";
  // The object's z (up) turned 90 degrees about world +y: now world +x.
  EXPECT_TRUE(p.rotate(Vec3d::UnitZ()).isApprox(Vec3d(1, 0, 0), 1e-12));
  EXPECT_TRUE(p.rotate(Vec3d::UnitX()).isApprox(Vec3d(0, 1, 0), 1e-12));
  EXPECT_NEAR(AngleBetween(ObjectPoseAt(s, 0, 4.0), pose), 0, 1e-12) << "a full turn";
  EXPECT_TRUE(SceneMoves(s));
  EXPECT_EQ(MotionEnd(s), std::numeric_limits<double>::infinity());
}

// A torso swaying and turning on keys, an upper arm hanging from its shoulder (rolled 180
// degrees, so the cylinder runs down), a forearm bending at the elbow and the hand on it.
const std::string kDancer =
    "  - name: torso\n"                                                // 11
    "    shape: box\n"                                                 // 12
    "    size: [0.3, 0.2, 0.5]\n"                                      // 13
    "    material: white\n"                                            // 14
    "    motion:\n"                                                    // 15
    "      keys:\n"                                                    // 16
    "        - {t: 0, position: [0, 0, 1]}\n"                          // 17
    "        - {t: 2, position: [1, 0, 1], yaw: 90}\n"                 // 18
    "  - name: upper_arm\n"                                            // 19
    "    shape: cylinder\n"                                            // 20
    "    radius: 0.04\n"                                               // 21
    "    height: 0.3\n"                                                // 22
    "    material: white\n"                                            // 23
    "    position: [0.2, 0, 0.4]\n"                                    // 24
    "    rotation: [180, 0, 0]\n"                                      // 25
    "    motion: {parent: torso}\n"                                    // 26
    "  - name: forearm\n"                                              // 27
    "    shape: cylinder\n"                                            // 28
    "    radius: 0.035\n"                                              // 29
    "    height: 0.25\n"                                               // 30
    "    material: white\n"                                            // 31
    "    motion:\n"                                                    // 32
    "      parent: upper_arm\n"                                        // 33
    "      keys:\n"                                                    // 34
    "        - {t: 0, position: [0, 0, 0.3]}\n"                        // 35
    "        - {t: 2, position: [0, 0, 0.3], rotation: [60, 0, 0]}\n"  // 36
    "      period: 4\n"                                                // 37
    "  - {name: hand, shape: sphere, radius: 0.05, material: white, position: [0, 0, 0.25],\n"
    "     motion: {parent: forearm}}\n";

TEST(SceneMotion, AHandOnAnArmOnAMovingTorso) {
  auto parsed = ParseScene(Dynamic(kDancer), "dancer.yaml");
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  const Scene& s = *parsed;
  ASSERT_EQ(s.objects.size(), 4u);
  EXPECT_EQ(s.objects[1].motion.parent, "torso");
  // t = 1: torso at (0.5, 0, 1) yawed 45 degrees; the elbow bent 30 degrees about x.
  const double c = std::cos(30 * kDeg), sn = std::sin(30 * kDeg), r = std::sqrt(0.5);
  // Hand centre in the upper arm's frame: the elbow 0.3 m down its z, the forearm turned about x.
  const Vec3d in_arm(0, -0.25 * sn, 0.3 + 0.25 * c);
  // Rolled 180 degrees: (x, y, z) -> (x, -y, -z), from the shoulder at (0.2, 0, 0.4).
  const Vec3d in_torso(0.2 + in_arm.x(), -in_arm.y(), 0.4 - in_arm.z());
  const Vec3d world(0.5 + r * (in_torso.x() - in_torso.y()), r * (in_torso.x() + in_torso.y()),
                    1 + in_torso.z());
  EXPECT_TRUE(ObjectPoseAt(s, 3, 1.0).translation().isApprox(world, 1e-12))
      << ObjectPoseAt(s, 3, 1.0).translation().transpose() << " vs " << world.transpose();
  // At rest (t = 0) the arm hangs straight: the hand 0.55 m below the shoulder.
  EXPECT_TRUE(ObjectPoseAt(s, 3, 0.0).translation().isApprox(Vec3d(0.2, 0, 1.4 - 0.55), 1e-12));
  // The hand rides on moving parents, so it moves though its own motion has no keys.
  EXPECT_FALSE(s.objects[3].motion.moves());
  // One pass over every object gives the same poses, bit for bit.
  for (double t : {0.0, 0.7, 1.0, 3.3}) {
    const auto all = ObjectPosesAt(s, t);
    for (std::size_t i = 0; i < s.objects.size(); ++i) {
      EXPECT_EQ(all[i].translation(), ObjectPoseAt(s, i, t).translation()) << i << " " << t;
      EXPECT_EQ(all[i].rotation().coeffs(), ObjectPoseAt(s, i, t).rotation().coeffs());
    }
  }
  EXPECT_EQ(MotionEnd(s), std::numeric_limits<double>::infinity());  // the forearm's period
}

TEST(SceneMotion, SceneAtPlacesEveryObjectAndKeepsTheMotion) {
  auto parsed = ParseScene(Dynamic(kDancer), "dancer.yaml");
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  const Scene at = SceneAt(*parsed, 1.0);
  ASSERT_TRUE(ValidateScene(at).ok()) << ValidateScene(at).ToString();
  for (std::size_t i = 0; i < at.objects.size(); ++i) {
    EXPECT_EQ(at.objects[i].pose.translation(), ObjectPoseAt(*parsed, i, 1.0).translation());
  }
  // Motions kept: the copy moves as the scene does, and SceneAt of it changes nothing.
  const Scene again = SceneAt(at, 1.0);
  for (std::size_t i = 0; i < at.objects.size(); ++i) {
    EXPECT_EQ(again.objects[i].pose.translation(), at.objects[i].pose.translation());
    EXPECT_EQ(again.objects[i].pose.rotation().coeffs(), at.objects[i].pose.rotation().coeffs());
    for (double t : {0.0, 2.5}) {
      EXPECT_TRUE(ObjectPoseAt(at, i, t).translation().isApprox(
          ObjectPoseAt(*parsed, i, t).translation(), 1e-15))
          << i << " " << t;
    }
  }
}

TEST(SceneMotion, TheFloorPlanUsesTheWorldPoseAtRest) {
  const std::string objects =
      kSwayingBox +
      "  - {name: crate, shape: box, size: [0.4, 0.4, 0.4], material: white, position: [1, 1, 0],\n"
      "     motion: {parent: box}}\n";
  auto s = ParseScene(Dynamic(objects), "d.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const FloorPlan plan(*s);
  ASSERT_EQ(plan.obstacles().size(), 2u);
  // The crate stands 1 m off the box, which is at the origin at t = 0.
  EXPECT_FALSE(plan.IsWalkable({1, 1}));
  EXPECT_TRUE(plan.IsWalkable({-1.5, 1.5}));
  Eigen::AlignedBox2d crate;
  for (const Vec2d& p : plan.obstacles()[1]) crate.extend(p);
  EXPECT_TRUE(crate.center().isApprox(Vec2d(1, 1), 1e-12));
}

TEST(SceneMotion, StaticScenesKeepTheirFloorPlan) {
  const auto s = LoadScene(std::string(SOI_TEST_DATA_DIR) + "/scenes/l_hall.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_FALSE(SceneMoves(*s));
  const FloorPlan plan(*s);
  std::size_t k = 0;
  for (const Object& o : s->objects) {
    if (!o.obstacle) continue;
    std::vector<Vec2d> xy;
    for (const Vec3d& p : o.HullPoints()) xy.emplace_back(p.x(), p.y());
    ASSERT_LT(k, plan.obstacles().size());
    EXPECT_EQ(plan.obstacles()[k++], ConvexHull(std::move(xy))) << o.name;
  }
}

TEST(SceneMotionParse, MotionSectionAndRotation) {
  const std::string objects =
      "  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
      "     rotation: [10, 20, 30]}\n"
      "  - name: b\n"
      "    shape: sphere\n"
      "    radius: 0.2\n"
      "    material: white\n"
      "    motion:\n"
      "      parent: a\n"
      "      period: 3\n"
      "      spin: {axis: [0, 0, 2], rate: 45}\n"
      "      keys:\n"
      "        - {t: 0.5, position: [0, -1, 1], quaternion: [0, 0, 0, 1]}\n"
      "        - {t: 1.5, position: [0, 1, 1], yaw: 90}\n"
      "        - {t: 2.5, position: [0, 1, 2], rotation: [0, 90, 0]}\n";
  auto s = ParseScene(Dynamic(objects), "p.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const geom::Mat3d R = s->objects[0].pose.rotationMatrix();
  EXPECT_TRUE(R.isApprox(geom::RotationFromYawPitchRoll(30 * kDeg, 20 * kDeg, 10 * kDeg), 1e-12));
  const Motion& m = s->objects[1].motion;
  EXPECT_EQ(m.parent, "a");
  EXPECT_EQ(m.period, 3.0);
  EXPECT_EQ(m.spin_axis, Vec3d(0, 0, 1));
  EXPECT_DOUBLE_EQ(m.spin_rate, 45 * kDeg);
  ASSERT_EQ(m.keys.size(), 3u);
  EXPECT_EQ(m.keys[0].t, 0.5);
  EXPECT_TRUE(m.keys[0].pose.rotate(Vec3d::UnitX()).isApprox(Vec3d(-1, 0, 0), 1e-12));
  EXPECT_TRUE(m.keys[1].pose.rotate(Vec3d::UnitX()).isApprox(Vec3d(0, 1, 0), 1e-12));
  EXPECT_TRUE(m.keys[2].pose.rotate(Vec3d::UnitX()).isApprox(Vec3d(0, 0, -1), 1e-12));
  // Object::pose of a keyed object: its keys at t = 0, in the parent's frame.
  EXPECT_EQ(s->objects[1].pose.translation(), ObjectPoseAt(OneObject(m), 0, 0).translation());
  EXPECT_EQ(s->locations.at("objects[1].motion.keys[2].t").line, 24);
}

TEST(SceneMotionParse, ErrorsNameFileLineAndField) {
  struct Case {
    std::string objects, expected;
  };
  const Case cases[] = {
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
       "     motion: {spin: {axis: [0, 0, 0], rate: 10}}}\n",
       "m.yaml:12:28: objects[0].motion.spin.axis: spin axis must not be zero"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
       "     motion: {keys: [{t: 0, position: [0, 0, 0]}]}}\n",
       "m.yaml:11:71: objects[0].position: 'position' is given by the motion's keys here"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
       "     yaw: 10, rotation: [0, 0, 10]}\n",
       "m.yaml:12:25: objects[0].rotation: give one of yaw, quaternion [w, x, y, z] or rotation "
       "[roll, pitch, yaw], not yaw and rotation together"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white,\n"
       "     motion: {keys: [{t: 0, position: [0, 0, 0], quaternion: [1, 0, 0, 0], yaw: 3}]}}\n",
       "m.yaml:12:62: objects[0].motion.keys[0].quaternion: give one of yaw, quaternion [w, x, y, "
       "z] or rotation [roll, pitch, yaw], not yaw and quaternion together"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
       "     motion: {perod: 2}}\n",
       "m.yaml:12:15: objects[0].motion.perod: unknown key 'perod' (did you mean 'period'?)"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
       "     motion: {period: -1}}\n",
       "m.yaml:12:23: objects[0].motion.period: expected a number in seconds > 0, got '-1'"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
       "     motion: {keys: []}}\n",
       "m.yaml:12:21: objects[0].motion.keys: expected a sequence of 1 to 100000, got a sequence "
       "of 0"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white,\n"
       "     motion: {keys: [{t: x, position: [0, 0, 0]}]}}\n",
       "m.yaml:12:26: objects[0].motion.keys[0].t: expected a number in seconds, got 'x'"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white,\n"
       "     motion: {keys: [{t: 0}]}}\n",
       "objects[0].motion.keys[0].position: missing required field"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
       "     motion: {spin: {rate: fast}}}\n",
       "m.yaml:12:28: objects[0].motion.spin.rate: expected a number in degrees per second, got "
       "'fast'"},
  };
  for (const Case& c : cases) {
    const auto s = ParseScene(Dynamic(c.objects), "m.yaml");
    ASSERT_FALSE(s.ok()) << c.objects;
    EXPECT_THAT(s.status().message(), HasSubstr(c.expected)) << c.objects;
  }
}

TEST(SceneMotionValidate, ErrorsNameFileLineAndField) {
  struct Case {
    std::string objects;
    bool dynamic;
    std::string expected;
  };
  const std::string box_a =
      "  - {name: a, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n";
  const Case cases[] = {
      {box_a + "     motion: {parent: b}}\n" +
           "  - {name: b, shape: box, size: [1, 1, 1], material: white, position: [0, 0, 0],\n"
           "     motion: {parent: a, spin: {rate: 5}}}\n",
       true, "m.yaml:14:23: objects[1].motion.parent: parents form a cycle: b -> a -> b"},
      {box_a + "     motion: {parent: a, spin: {rate: 5}}}\n", true,
       "objects[0].motion.parent: parents form a cycle: a -> a"},
      {box_a + "     motion: {parent: torsoo}}\n" + kSwayingBox, true,
       "m.yaml:12:23: objects[0].motion.parent: unknown parent object 'torsoo'"},
      {box_a + "     motion: {parent: bx}}\n" + kSwayingBox, true,
       "unknown parent object 'bx' (did you mean 'box'?)"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white,\n"
       "     motion: {keys: [{t: 1, position: [0, 0, 0]}, {t: 1, position: [1, 0, 0]}]}}\n",
       true,
       "m.yaml:12:55: objects[0].motion.keys[1].t: key times must increase strictly: 1 s after "
       "1 s"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white,\n"
       "     motion: {period: 1.5, keys: [{t: 0, position: [0, 0, 0]}, {t: 2, position: [1, 0, "
       "0]}]}}\n",
       true,
       "m.yaml:12:23: objects[0].motion.period: period 1.5 s is shorter than the keys' span (2 s"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white,\n"
       "     motion: {period: 2, keys: [{t: 0, position: [0, 0, 0]}]}}\n",
       false, "objects[0].motion.period: a period repeats keys: give at least two"},
      {box_a + "     motion: {parent: box}, close_up: true}\n" + kSwayingBox, true,
       "m.yaml:12:39: objects[0].close_up: a moving object cannot be a close-up object"},
      {"  - {name: a, shape: box, size: [1, 1, 1], material: white,\n"
       "     motion: {keys: [{t: 0, position: [0, 0, 0]}]}}\n",
       true, "m.yaml:2:25: capabilities.dynamic: declares a dynamic scene, but nothing moves"},
      {box_a + "     motion: {parent: box}}\n" + kSwayingBox, false,
       "m.yaml:14:14: objects[1].motion: the object moves, but the scene does not declare "
       "capabilities.dynamic: true"},
  };
  for (const Case& c : cases) {
    const auto s = ParseScene(Dynamic(c.objects, c.dynamic), "m.yaml");
    ASSERT_FALSE(s.ok()) << c.objects;
    EXPECT_THAT(s.status().message(), HasSubstr(c.expected)) << c.objects;
  }
  // A static scene needs no capabilities.dynamic; a still object may have a parent.
  const auto still = ParseScene(Dynamic(box_a + "     motion: {parent: b}}\n" +
                                            "  - {name: b, shape: box, size: [1, 1, 1], "
                                            "material: white, position: [1, 1, 0]}\n",
                                        false),
                                "m.yaml");
  ASSERT_TRUE(still.ok()) << still.status().ToString();
  EXPECT_FALSE(still->capabilities.dynamic);
  EXPECT_EQ(ObjectPoseAt(*still, 0, 0).translation(), Vec3d(1, 1, 0));
}

TEST(SceneMotionValidate, ScenesBuiltInCode) {
  Motion m;
  m.keys = {{0.0, {}}, {std::numeric_limits<double>::quiet_NaN(), {}}};
  m.spin_rate = 1;
  m.spin_axis = Vec3d(0, 0, 2);
  Scene s = OneObject(m);
  s.capabilities.dynamic = true;
  const std::string msg = ValidateScene(s).ToString();
  EXPECT_THAT(msg, HasSubstr("objects[0].motion.keys[1].t: key time must be a finite number"));
  EXPECT_THAT(msg, HasSubstr("objects[0].motion.spin.axis: spin axis must be a unit vector"));
  // Evaluating it anyway stays finite.
  const geom::SE3d p = ObjectPoseAt(s, 0, 0.5);
  EXPECT_TRUE(p.translation().allFinite() && p.rotation().coeffs().allFinite());
}

// Every built-in scene loads and validates; the dynamic ones move, the others hold still.
TEST(SceneMotion, EveryBuiltInSceneLoads) {
  int dynamic = 0;
  for (const auto& e : std::filesystem::directory_iterator(SOI_SCENES_DIR)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".yaml" || name.find("-survey") != std::string::npos) continue;
    SCOPED_TRACE(name);
    const auto s = LoadScene(e.path());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    EXPECT_EQ(SceneMoves(*s), s->capabilities.dynamic);
    dynamic += s->capabilities.dynamic ? 1 : 0;
  }
  EXPECT_GE(dynamic, 1) << "scenes/stage.yaml";
}

// The built-in dynamic scene: slow enough for optical flow between frames, and the cameras'
// strip south of the dancer clear at every time.
TEST(SceneMotion, TheStageMovesSlowlyAndKeepsTheCamerasStripClear) {
  const auto s = LoadScene(std::string(SOI_SCENES_DIR) + "/stage.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  constexpr double kDt = 2e-3;
  double fastest = 0, highest = 0;
  std::string fastest_object;
  std::vector<std::vector<Vec3d>> before;
  for (int k = 0; k <= static_cast<int>(6.0 / kDt); ++k) {
    const auto poses = ObjectPosesAt(*s, k * kDt);
    std::vector<std::vector<Vec3d>> now;
    for (std::size_t i = 0; i < s->objects.size(); ++i) {
      now.push_back(s->objects[i].HullPoints(poses[i]));
      for (std::size_t j = 0; j < now[i].size(); ++j) {
        const Vec3d& p = now[i][j];
        ASSERT_GT(p.y(), -2.5) << s->objects[i].name << " at t = " << k * kDt;
        ASSERT_GT(p.z(), -1e-9) << s->objects[i].name << " at t = " << k * kDt;
        highest = std::max(highest, s->objects[i].name == "head" ? p.z() : 0.0);
        if (k == 0) continue;
        const double v = (p - before[i][j]).norm() / kDt;
        if (v > fastest) {
          fastest = v;
          fastest_object = s->objects[i].name;
        }
      }
    }
    before = std::move(now);
  }
  EXPECT_LT(fastest, 1.2) << fastest_object;
  EXPECT_NEAR(highest, 1.7, 0.05) << "the dancer's height";
  std::printf("stage: fastest point %.2f m/s (%s), the dancer %.2f m tall\n", fastest,
              fastest_object.c_str(), highest);
}

}  // namespace
}  // namespace soi::scene
