// Cart physics: straight lines, turns on the spot, ramps through the simulated drive,
// collisions and slip, all in simulated time.
#include <gtest/gtest.h>

#include <cmath>

#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/zlac8015d.hpp"

namespace soi::sim {
namespace {

constexpr double kDt = 0.001;

CartGeometry Geometry() {
  CartGeometry g;
  g.wheel_diameter_m = 0.2;  // radius 0.1 m
  g.track_width_m = 0.5;
  g.footprint_radius_m = 0.3;
  return g;
}

TEST(CartPhysics, StraightLine) {
  CartPhysics cart(Geometry(), {}, {0, 0, 0.3});
  for (int i = 0; i < 2000; ++i) cart.Step(kDt, 2.0, 2.0);  // 0.2 m/s for 2 s
  EXPECT_NEAR(cart.pose().x, 0.4 * std::cos(0.3), 1e-12);
  EXPECT_NEAR(cart.pose().y, 0.4 * std::sin(0.3), 1e-12);
  EXPECT_NEAR(cart.pose().theta, 0.3, 1e-12);
}

TEST(CartPhysics, TurnOnTheSpot) {
  CartPhysics cart(Geometry(), {}, {1, 2, 0});
  // v = 0, w = (vr - vl) / track = (0.1 + 0.1) / 0.5 = 0.4 rad/s.
  for (int i = 0; i < 1000; ++i) cart.Step(kDt, -1.0, 1.0);
  EXPECT_NEAR(cart.pose().x, 1.0, 1e-12);
  EXPECT_NEAR(cart.pose().y, 2.0, 1e-12);
  EXPECT_NEAR(cart.pose().theta, 0.4, 1e-12);
}

TEST(CartPhysics, ArcIsExactWhateverTheStep) {
  CartPhysics fine(Geometry(), {}, {0, 0, 0}), coarse(Geometry(), {}, {0, 0, 0});
  for (int i = 0; i < 10000; ++i) fine.Step(1e-4, 1.0, 3.0);
  coarse.Step(1.0, 1.0, 3.0);
  EXPECT_NEAR(fine.pose().x, coarse.pose().x, 1e-12);
  EXPECT_NEAR(fine.pose().y, coarse.pose().y, 1e-12);
  // Circle of radius v / w = 0.2 / 0.4 = 0.5 m about (0, 0.5).
  EXPECT_NEAR(std::hypot(coarse.pose().x, coarse.pose().y - 0.5), 0.5, 1e-12);
}

TEST(CartPhysics, RampThroughTheDrive) {
  // The drive ramps 0 -> 60 rpm (1 rev/s = 2 pi rad/s) at 1000 rpm per 1000 ms: 60 ms ramp.
  Zlac8015d drive;
  drive.Advance(0);
  using namespace zlac;
  ASSERT_EQ(drive.WriteSingle(0, kAccelTimeLeft, 1000), ModbusException::kNone);
  ASSERT_EQ(drive.WriteSingle(0, kAccelTimeRight, 1000), ModbusException::kNone);
  ASSERT_EQ(drive.WriteSingle(0, kControlWord, kCmdEnable), ModbusException::kNone);
  const uint16_t v[2] = {60, 60};
  ASSERT_EQ(drive.WriteMultiple(0, kTargetSpeedLeft, v), ModbusException::kNone);
  CartPhysics cart(Geometry(), {}, {0, 0, 0});
  for (int i = 1; i <= 1000; ++i) {
    drive.Advance(static_cast<int64_t>(i) * 1'000'000);
    const double l = drive.output(Wheel::kLeft).speed_rpm * 2 * M_PI / 60;
    const double r = drive.output(Wheel::kRight).speed_rpm * 2 * M_PI / 60;
    cart.Step(kDt, l, r);
  }
  // 1 s at 2 pi * 0.1 m/s, less half the 60 ms ramp at full speed.
  const double expected = 2 * M_PI * 0.1 * (1.0 - 0.5 * 0.06);
  EXPECT_NEAR(cart.pose().x, expected, 2e-3 * 2 * M_PI * 0.1);
}

TEST(CartPhysics, WallStopsTheCartAndFiresTheFrontBumper) {
  const std::vector<Segment2> wall = {{{1.0, -5.0}, {1.0, 5.0}}};
  CartPhysics cart(Geometry(), wall, {0, 0, 0});
  bool bumped = false;
  for (int i = 0; i < 10000 && !bumped; ++i) {
    const StepResult r = cart.Step(kDt, 5.0, 5.0);
    if (r.collided) {
      bumped = true;
      EXPECT_TRUE(r.bumper_front);
      EXPECT_FALSE(r.bumper_rear);
      EXPECT_EQ(r.left_wheel_rad, 0.0);  // blocked wheels do not turn
    }
  }
  ASSERT_TRUE(bumped);
  EXPECT_NEAR(cart.pose().x, 0.7, 5e-4);  // footprint edge at the wall, within one step
  EXPECT_GE(cart.Clearance(cart.pose()), 0.0);
  // It can back away.
  const StepResult back = cart.Step(0.1, -1.0, -1.0);
  EXPECT_FALSE(back.collided);
  EXPECT_LT(cart.pose().x, 0.7);
}

TEST(CartPhysics, ReversingIntoAWallFiresTheRearBumper) {
  const std::vector<Segment2> wall = {{{-1.0, -5.0}, {-1.0, 5.0}}};
  CartPhysics cart(Geometry(), wall, {0, 0, 0});
  StepResult r;
  for (int i = 0; i < 10000 && !r.collided; ++i) r = cart.Step(kDt, -5.0, -5.0);
  EXPECT_TRUE(r.bumper_rear);
}

TEST(CartPhysics, SlipMovesLessThanTheEncodersCount) {
  CartPhysics cart(Geometry(), {}, {0, 0, 0});
  cart.SetSlip({0.25, 0.0, 0.0});
  double encoder_rad = 0;
  for (int i = 0; i < 1000; ++i) encoder_rad += cart.Step(kDt, 2.0, 2.0).left_wheel_rad;
  EXPECT_NEAR(encoder_rad, 2.0, 1e-9);
  EXPECT_NEAR(cart.pose().x, 0.75 * 2.0 * 0.1, 1e-12);
}

TEST(CartPhysics, SlipBurstThenTraction) {
  CartPhysics cart(Geometry(), {}, {0, 0, 0});
  cart.SlipBurst(1.0, 0.5);  // wheels spin in place for 0.5 s
  for (int i = 0; i < 1000; ++i) cart.Step(kDt, 2.0, 2.0);
  EXPECT_NEAR(cart.pose().x, 0.5 * 2.0 * 0.1, 1e-3);
}

TEST(CartPhysics, EncoderNoiseIsSeeded) {
  CartPhysics a(Geometry(), {}, {0, 0, 0}, 7), b(Geometry(), {}, {0, 0, 0}, 7);
  a.SetSlip({0, 0, 1e-3});
  b.SetSlip({0, 0, 1e-3});
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(a.Step(kDt, 1, 1).left_wheel_rad, b.Step(kDt, 1, 1).left_wheel_rad);
  }
}

TEST(CartPhysics, CameraPoseFollowsMounting) {
  CartGeometry g = Geometry();
  g.camera_offset_m = {0.1, 0.0, 1.5};
  CartPhysics cart(g, {}, {2.0, 3.0, M_PI / 2});
  const geom::SE3d cam = cart.camera_pose();
  EXPECT_NEAR(cam.translation().x(), 2.0, 1e-12);
  EXPECT_NEAR(cam.translation().y(), 3.1, 1e-12);
  EXPECT_NEAR(cam.translation().z(), 1.5, 1e-12);
}

}  // namespace
}  // namespace soi::sim
