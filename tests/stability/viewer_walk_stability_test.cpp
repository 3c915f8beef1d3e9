// The walk state machine on extreme input: huge and non-finite time steps, drags and wheel
// turns, hours of turning, a region that is a sliver; the pose stays finite, inside and in range.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "soi/host/viewer/walk_state.hpp"

namespace soi::viewer {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

void ExpectSane(const WalkState& w, const WalkState::RegionFn& inside) {
  const ViewerPose& p = w.pose();
  ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y));
  EXPECT_TRUE(inside({p.x, p.y}));
  EXPECT_GT(p.yaw_deg, -180.0 - 1e-9);
  EXPECT_LE(p.yaw_deg, 180.0 + 1e-9);
  EXPECT_LE(std::abs(p.pitch_deg), 60.0);
  EXPECT_GE(p.fov_deg, 20.0);
  EXPECT_LE(p.fov_deg, 120.0);
}

TEST(ViewerWalkStability, NonFiniteAndHugeInputsAreIgnoredOrClamped) {
  auto inside = [](const geom::Vec2d& p) { return p.norm() <= 1.0; };
  WalkState w(ViewerPose{0, 0, 0, 0, 60}, WalkOptions{}, inside);
  w.KeyDown(WalkKey::kForward);
  for (double dt : {kNaN, -1.0, kInf, 1e300, 1e-300, 0.0}) {
    w.Advance(dt);
    ExpectSane(w, inside);
  }
  for (double d : {kNaN, kInf, -kInf, 1e308, -1e308}) {
    w.Drag(d, d);
    w.Wheel(d);
    ExpectSane(w, inside);
  }
  EXPECT_TRUE(std::isfinite(w.time_s()));
}

TEST(ViewerWalkStability, HoursOfTurningKeepTheHeadingWrapped) {
  auto inside = [](const geom::Vec2d&) { return true; };
  WalkState w(ViewerPose{0, 0, 179.999, 0, 60}, WalkOptions{}, inside);
  w.KeyDown(WalkKey::kTurnLeft);
  for (int i = 0; i < 360000; ++i) w.Advance(0.01);  // an hour at 100 Hz, 600 turns
  ExpectSane(w, inside);
  EXPECT_NEAR(w.pose().yaw_deg, 179.999, 1e-6);
}

TEST(ViewerWalkStability, ASliverRegionNeverLetsTheViewerOut) {
  // A 1 mm wide corridor along a diagonal: most steps leave it; the viewer slides or stops.
  auto inside = [](const geom::Vec2d& p) {
    return std::abs(p.x() - p.y()) <= 0.001 && p.x() >= 0 && p.x() <= 10;
  };
  WalkState w(ViewerPose{0, 0, 45, 0, 60}, WalkOptions{}, inside);
  w.KeyDown(WalkKey::kForward);
  w.KeyDown(WalkKey::kStrafeLeft);
  for (int i = 0; i < 10000; ++i) {
    w.Advance(0.016);
    if (i % 7 == 0) w.Drag(3, 0);
    ASSERT_TRUE(inside({w.pose().x, w.pose().y})) << "step " << i;
  }
  ExpectSane(w, inside);
}

TEST(ViewerWalkStability, PolylineWithRepeatedAndTinySegments) {
  const std::vector<geom::Vec2d> pts = {{0, 0}, {0, 0}, {1e-12, 0}, {1, 0}, {1, 0}, {1, 1e-9}};
  const auto s = SamplePolyline(pts, 0.3, 30, 60);
  ASSERT_FALSE(s.empty());
  for (const PathSample& p : s) {
    ASSERT_TRUE(std::isfinite(p.pose.x) && std::isfinite(p.pose.y) &&
                std::isfinite(p.pose.yaw_deg));
  }
  EXPECT_NEAR(s.back().pose.x, 1.0, 0.3 / 30 + 1e-9);
}

}  // namespace
}  // namespace soi::viewer
