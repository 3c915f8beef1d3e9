#include <gtest/gtest.h>

#include <random>

#include "soi/common/geometry/transform.hpp"

namespace soi::geom {
namespace {

SE3d RandomPose(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return SE3d::FromAngleAxis(Vec3d(n(rng), n(rng), n(rng)), Vec3d(n(rng), n(rng), n(rng)) * 5.0);
}

TEST(SE3, ComposeAndInverse) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 100; ++i) {
    const SE3d a = RandomPose(rng), b = RandomPose(rng);
    const Vec3d p(0.3, -2.0, 7.0);
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
    EXPECT_LT((a.inverse() * (a * p) - p).norm(), 1e-12);
    EXPECT_LT(((a.matrix() * p.homogeneous()).head<3>() - a * p).norm(), 1e-12);
  }
}

TEST(SE3, ExpLogRoundTrip) {
  for (double angle : {0.0, 1e-12, 1e-6, 0.5, 3.0, M_PI - 1e-9}) {
    const Vec3d w = Vec3d(1, 2, -0.5).normalized() * angle;
    const Vec3d back = SE3d::LogSO3(SE3d::ExpSO3(w));
    EXPECT_NEAR((back - w).norm(), 0.0, 1e-12) << "angle " << angle;
  }
}

TEST(SE2, ComposeInverseAndLift) {
  const SE2d a{1.0, 2.0, 0.7}, b{-0.5, 0.25, -2.9};
  const SE2d ab = a * b;
  const SE2d id = ab * ab.inverse();
  EXPECT_NEAR(id.x, 0, 1e-12);
  EXPECT_NEAR(id.y, 0, 1e-12);
  EXPECT_NEAR(id.theta, 0, 1e-12);
  // Lifting to SE(3) commutes with composition and projection recovers the planar pose.
  const SE3d lifted = LiftToSE3(a, 1.5) * LiftToSE3(b, 0.0);
  const SE2d back = ProjectToSE2(lifted);
  EXPECT_NEAR(back.x, ab.x, 1e-12);
  EXPECT_NEAR(back.y, ab.y, 1e-12);
  EXPECT_NEAR(back.theta, ab.theta, 1e-12);
  EXPECT_NEAR(lifted.translation().z(), 1.5, 1e-12);
}

TEST(SE2, WrapAngle) {
  EXPECT_NEAR(SE2d::WrapAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(SE2d::WrapAngle(-0.5), -0.5, 1e-15);
}

TEST(Interpolate, EndpointsAndMidpoint) {
  const SE3d a = SE3d::FromAngleAxis(Vec3d(0, 0, 0.2), Vec3d(0, 0, 1));
  const SE3d b = SE3d::FromAngleAxis(Vec3d(0, 0, 1.0), Vec3d(2, 0, 1));
  const SE3d m = Interpolate(a, b, 0.5);
  EXPECT_NEAR(m.translation().x(), 1.0, 1e-12);
  EXPECT_NEAR(ProjectToSE2(m).theta, 0.6, 1e-12);
  // Planar interpolation goes the short way around the circle.
  const SE2d c = Interpolate(SE2d{0, 0, 3.0}, SE2d{0, 0, -3.0}, 0.5);
  EXPECT_NEAR(std::abs(c.theta), M_PI, 1e-12);
}

TEST(YawPitchRoll, RoundTripAndGimbalLock) {
  for (double pitch : {-1.2, 0.0, 0.4}) {
    const auto ypr = YawPitchRollFromRotation(RotationFromYawPitchRoll(0.3, pitch, -0.8));
    EXPECT_NEAR(ypr[0], 0.3, 1e-12);
    EXPECT_NEAR(ypr[1], pitch, 1e-12);
    EXPECT_NEAR(ypr[2], -0.8, 1e-12);
  }
  const Mat3d R = RotationFromYawPitchRoll(0.3, M_PI / 2, 0.1);
  const auto ypr = YawPitchRollFromRotation(R);
  EXPECT_TRUE(ypr.allFinite());
  EXPECT_LT((RotationFromYawPitchRoll(ypr[0], ypr[1], ypr[2]) - R).norm(), 1e-7);
}

}  // namespace
}  // namespace soi::geom
