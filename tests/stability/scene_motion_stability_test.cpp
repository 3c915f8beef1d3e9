// Object motion on the cases that break naive code: scene times far from the keys, keys a
// nanosecond apart, half-turn slerps, very fast spins, non-finite times.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "scene_motion_util.hpp"
#include "soi/common/scene/motion.hpp"

namespace soi::scene {
namespace {

constexpr double kDeg = M_PI / 180.0;

using testing::OneObject;

bool Finite(const geom::SE3d& p) {
  return p.translation().allFinite() && p.rotation().coeffs().allFinite() &&
         std::abs(p.rotation().norm() - 1) < 1e-12;
}

TEST(MotionStability, AHugeTimeWithAPeriodIsAsExactAsASmallOne) {
  Motion m;
  m.keys = {{0.0, geom::SE3d::Translation({0, 0, 0})},
            {0.7, geom::SE3d::FromAngleAxis({0, 0, 2.0}, {1.3, -0.4, 0.2})},
            {1.5, geom::SE3d::FromAngleAxis({0.5, 0, 0}, {2, 2, 1})}};
  m.period = 2.0;
  const Scene s = OneObject(m);
  // 1e9 s is a whole number of periods: the pose there is the pose at the phase.
  for (double phase : {0.0, 0.1, 0.35, 0.7, 1.0, 1.5, 1.75, 1.999}) {
    const double t = 1e9 + phase;
    const double exact_phase = t - 1e9;  // what t is in double, without rounding
    const geom::SE3d far = ObjectPoseAt(s, 0, t), near = ObjectPoseAt(s, 0, exact_phase);
    ASSERT_TRUE(Finite(far)) << phase;
    EXPECT_LT((far.translation() - near.translation()).norm(), 1e-9) << phase;
    EXPECT_LT(far.rotation().angularDistance(near.rotation()), 1e-9) << phase;
  }
  const double big = 1e15 + 0.5;  // still a whole number of periods plus a half
  EXPECT_LT((ObjectPoseAt(s, 0, big).translation() - ObjectPoseAt(s, 0, 0.5).translation()).norm(),
            1e-9);
  for (double t :
       {1e300, -1e300, std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_TRUE(Finite(ObjectPoseAt(s, 0, t))) << t;
  }
  m.period = 0;
  const Scene once = OneObject(m);
  EXPECT_EQ(ObjectPoseAt(once, 0, 1e300).translation(), Vec3d(2, 2, 1));
  EXPECT_EQ(ObjectPoseAt(once, 0, std::numeric_limits<double>::quiet_NaN()).translation(),
            Vec3d(0, 0, 0));
}

TEST(MotionStability, KeysANanosecondApart) {
  Motion m;
  m.keys = {{5.0, geom::SE3d::Translation({0, 0, 0})},
            {5.0 + 1e-9, geom::SE3d::FromAngleAxis({0, 0, 1.0}, {1, 0, 0})},
            {5.0 + 2e-9, geom::SE3d::Translation({1, 1, 0})}};
  m.period = 1.0;
  const Scene s = OneObject(m);
  double last = -1;
  for (int k = 0; k <= 20; ++k) {
    const double t = 5.0 + k * 0.05e-9;
    const geom::SE3d p = ObjectPoseAt(s, 0, t);
    ASSERT_TRUE(Finite(p)) << k;
    // x rises monotonically to 1 over the first nanosecond, then holds.
    EXPECT_GE(p.translation().x(), last - 1e-12) << k;
    last = p.translation().x();
  }
  const double mid = ObjectPoseAt(s, 0, 5.0 + 0.5e-9).translation().x();
  EXPECT_NEAR(mid, 0.5, 1e-5);  // the key times themselves are rounded to 1e-15 s
  EXPECT_NEAR(ObjectPoseAt(s, 0, 5.0 + 1e-9).translation().x(), 1.0, 1e-12);
  // The long way back to the first key, then the nanosecond keys again a period later.
  EXPECT_TRUE(Finite(ObjectPoseAt(s, 0, 5.5)));
  EXPECT_NEAR(ObjectPoseAt(s, 0, 6.0 + 1e-9).translation().x(), 1.0, 1e-5);
}

TEST(MotionStability, HalfTurnBetweenKeys) {
  Motion m;
  // Yaw 0 to 180 degrees: the quaternions are orthogonal, the slerp must still be a rotation.
  m.keys = {{0.0, geom::SE3d()}, {1.0, geom::SE3d(Eigen::Quaterniond(0, 0, 0, 1), Vec3d::Zero())}};
  const Scene s = OneObject(m);
  for (int k = 0; k <= 10; ++k) {
    const double u = k / 10.0;
    const geom::SE3d p = ObjectPoseAt(s, 0, u);
    ASSERT_TRUE(Finite(p)) << u;
    EXPECT_NEAR(p.rotation().angularDistance(Eigen::Quaterniond::Identity()), u * M_PI, 1e-12) << u;
    // It turns about z: the z axis stays put.
    EXPECT_TRUE(p.rotate(Vec3d::UnitZ()).isApprox(Vec3d::UnitZ(), 1e-12)) << u;
  }
  // A key and its own negated quaternion are the same rotation: no turn in between.
  const Eigen::Quaterniond q(Eigen::AngleAxisd(2.0, Vec3d(1, 2, 3).normalized()));
  Motion same;
  same.keys = {{0.0, geom::SE3d(q, Vec3d::Zero())},
               {1.0, geom::SE3d(Eigen::Quaterniond(-q.coeffs()), Vec3d::Zero())}};
  const Scene t = OneObject(same);
  for (double u : {0.25, 0.5, 0.75}) {
    EXPECT_LT(ObjectPoseAt(t, 0, u).rotation().angularDistance(q), 1e-9) << u;
  }
}

TEST(MotionStability, AMillionDegreesPerSecond) {
  Motion m;
  m.spin_axis = Vec3d(0, 0, 1);
  m.spin_rate = 1e6 * kDeg;
  const geom::SE3d pose = geom::SE3d::Translation({1, 2, 3});
  const Scene s = OneObject(m, pose);
  // 1 ms: 1000 degrees, 280 past two whole turns.
  const geom::SE3d p = ObjectPoseAt(s, 0, 1e-3);
  EXPECT_LT(p.rotation().angularDistance(
                Eigen::Quaterniond(Eigen::AngleAxisd(280 * kDeg, Vec3d::UnitZ()))),
            1e-9);
  EXPECT_EQ(p.translation(), Vec3d(1, 2, 3));
  for (double t : {0.123, 1e3, 1e9, -1e9}) {
    const geom::SE3d q = ObjectPoseAt(s, 0, t);
    ASSERT_TRUE(Finite(q)) << t;
    EXPECT_EQ(q.translation(), Vec3d(1, 2, 3)) << t;
    // Rigid: a point 1 m off the axis stays 1 m off it, at its height.
    const Vec3d a = q * Vec3d(1, 0, 0.5);
    EXPECT_NEAR((a - Vec3d(1, 2, 3.5)).norm(), 1.0, 1e-12) << t;
  }
  // Infinite or NaN times spin nowhere rather than into NaN.
  EXPECT_TRUE(Finite(ObjectPoseAt(s, 0, std::numeric_limits<double>::infinity())));
  EXPECT_TRUE(Finite(ObjectPoseAt(s, 0, std::numeric_limits<double>::quiet_NaN())));
}

TEST(MotionStability, LongParentChainsAndCycles) {
  // A chain as long as a hostile file may make it: one pass, no recursion.
  Scene s;
  constexpr int kN = 20000;
  for (int i = 0; i < kN; ++i) {
    Object o;
    o.name = "link" + std::to_string(i);
    o.pose = geom::SE3d::Translation({0.001, 0, 0});
    if (i > 0) o.motion.parent = "link" + std::to_string(i - 1);
    s.objects.push_back(o);
  }
  s.objects[0].motion.spin_rate = 1;
  const auto poses = ObjectPosesAt(s, 0.0);
  EXPECT_NEAR(poses.back().translation().x(), kN * 0.001, 1e-9);
  // A cycle closing the chain: evaluation still ends, finite.
  s.objects[0].motion.parent = s.objects.back().name;
  EXPECT_TRUE(Finite(ObjectPosesAt(s, 1.0).back()));
  EXPECT_TRUE(Finite(ObjectPoseAt(s, 5, 1.0)));
  EXPECT_FALSE(ValidateScene(s).ok());
}

}  // namespace
}  // namespace soi::scene
