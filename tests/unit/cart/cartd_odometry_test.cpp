// The daemon's odometry history (interpolation at frame stamps) and the differential-drive arc.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "soi/cart/daemon/localizer.hpp"
#include "soi/cart/daemon/odometry_history.hpp"

namespace soi::cart::daemon {
namespace {

TEST(OdometryHistory, InterpolatesAndClamps) {
  OdometryHistory h;
  EXPECT_FALSE(h.At(0).has_value());
  h.Add({100, 1.0, 2.0, 10, 20});
  h.Add({200, 2.0, 4.0, 20, 40});
  h.Add({150, 9.0, 9.0, 0, 0});  // out of order: ignored
  EXPECT_EQ(h.size(), 2u);
  auto m = h.At(150);
  ASSERT_TRUE(m);
  EXPECT_DOUBLE_EQ(m->left_rad, 1.5);
  EXPECT_DOUBLE_EQ(m->right_rad, 3.0);
  EXPECT_EQ(m->left_counts, 15);
  bool extrapolated = false;
  EXPECT_DOUBLE_EQ(h.At(50)->left_rad, 1.0);
  EXPECT_DOUBLE_EQ(h.At(500, &extrapolated)->left_rad, 2.0);
  EXPECT_TRUE(extrapolated);
}

TEST(OdometryHistory, ForgetsOldSamples) {
  OdometryHistory h(1000);
  for (int i = 0; i < 100; ++i) h.Add({std::int64_t{100} * i, double(i), double(i), i, i});
  EXPECT_LE(h.size(), 12u);
  EXPECT_DOUBLE_EQ(h.Latest()->left_rad, 99.0);
}

TEST(RollWheels, StraightTurnAndArc) {
  const double d = 0.2, b = 0.5, r = 0.1;
  // Straight: both wheels one turn.
  geom::SE2d p = RollWheels({}, 2 * std::numbers::pi, 2 * std::numbers::pi, d, b);
  EXPECT_NEAR(p.x, 2 * std::numbers::pi * r, 1e-12);
  EXPECT_NEAR(p.y, 0, 1e-12);
  // On the spot: opposite wheels turn the cart by 2 r phi / b.
  p = RollWheels({}, -1.0, 1.0, d, b);
  EXPECT_NEAR(p.x, 0, 1e-12);
  EXPECT_NEAR(p.theta, 2 * r / b, 1e-12);
  // One arc equals many small steps of the same arc.
  geom::SE2d q;
  for (int i = 0; i < 10000; ++i) q = RollWheels(q, 3.0 / 10000, 5.0 / 10000, d, b);
  p = RollWheels({}, 3.0, 5.0, d, b);
  EXPECT_NEAR(p.x, q.x, 1e-9);
  EXPECT_NEAR(p.y, q.y, 1e-9);
  EXPECT_NEAR(p.theta, q.theta, 1e-9);
}

}  // namespace
}  // namespace soi::cart::daemon
