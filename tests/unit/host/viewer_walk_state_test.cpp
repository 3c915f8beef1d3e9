// The viewer's state machine without a window: keys, mouse and wheel to camera motion, the
// region it keeps to, the recorded path and its files, the input script.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "soi/host/viewer/walk_state.hpp"

namespace soi::viewer {
namespace {

// A 4 m x 2 m room.
bool InRoom(const geom::Vec2d& p) {
  return p.x() >= 0 && p.x() <= 4 && p.y() >= 0 && p.y() <= 2;
}

WalkState Make(double x, double y, double yaw) {
  ViewerPose p;
  p.x = x;
  p.y = y;
  p.yaw_deg = yaw;
  return WalkState(p, WalkOptions{}, InRoom);
}

TEST(ViewerWalkState, ForwardWalksAlongTheHeadingAtTheSpeed) {
  WalkState w = Make(1, 1, 0);
  w.KeyDown(WalkKey::kForward);
  for (int i = 0; i < 10; ++i) w.Advance(0.1);
  EXPECT_NEAR(w.pose().x, 1.5, 1e-9);  // 0.5 m/s for 1 s
  EXPECT_NEAR(w.pose().y, 1.0, 1e-9);
  w.KeyUp(WalkKey::kForward);
  w.Advance(1.0);
  EXPECT_NEAR(w.pose().x, 1.5, 1e-9);
  EXPECT_NEAR(w.time_s(), 2.0, 1e-12);
}

TEST(ViewerWalkState, StrafeIsPerpendicularAndDiagonalsAreNotFaster) {
  WalkState w = Make(2, 1, 90);  // facing +y: left is -x
  w.KeyDown(WalkKey::kStrafeLeft);
  w.Advance(1.0);
  EXPECT_NEAR(w.pose().x, 1.5, 1e-9);
  EXPECT_NEAR(w.pose().y, 1.0, 1e-9);
  w.KeyDown(WalkKey::kForward);
  w.Advance(1.0);
  EXPECT_NEAR(std::hypot(w.pose().x - 1.5, w.pose().y - 1.0), 0.5, 1e-9);
}

TEST(ViewerWalkState, TurnKeysDragAndWheel) {
  WalkState w = Make(1, 1, 170);
  w.KeyDown(WalkKey::kTurnLeft);
  w.Advance(0.5);  // 60 deg/s: 200 wraps to -160
  EXPECT_NEAR(w.pose().yaw_deg, -160, 1e-9);
  w.KeyUp(WalkKey::kTurnLeft);
  w.Drag(-100, 0);  // dragging left turns left by 0.2 deg/pixel
  EXPECT_NEAR(w.pose().yaw_deg, -140, 1e-9);
  w.Drag(50, 0);
  EXPECT_NEAR(w.pose().yaw_deg, -150, 1e-9);
  w.Drag(0, 1000);  // look down, clamped
  EXPECT_DOUBLE_EQ(w.pose().pitch_deg, -60);
  w.Wheel(2);  // zoom in
  EXPECT_DOUBLE_EQ(w.pose().fov_deg, 50);
  w.Wheel(-100);
  EXPECT_DOUBLE_EQ(w.pose().fov_deg, 120);
  w.Wheel(100);
  EXPECT_DOUBLE_EQ(w.pose().fov_deg, 20);
}

TEST(ViewerWalkState, SpeedSteps) {
  WalkState w = Make(1, 1, 0);
  w.ChangeSpeed(2);
  EXPECT_NEAR(w.speed_m_s(), 0.5 * 1.25 * 1.25, 1e-12);
  w.ChangeSpeed(-100);
  EXPECT_DOUBLE_EQ(w.speed_m_s(), 0.05);
  w.ChangeSpeed(1000);
  EXPECT_DOUBLE_EQ(w.speed_m_s(), 5.0);
}

TEST(ViewerWalkState, SlidesAlongTheBoundaryAndStopsInACorner) {
  WalkState w = Make(3.9, 1, 45);
  w.KeyDown(WalkKey::kForward);
  w.Advance(1.0);  // the x part would leave the room: only y moves
  EXPECT_TRUE(w.blocked());
  EXPECT_DOUBLE_EQ(w.pose().x, 3.9);
  EXPECT_NEAR(w.pose().y, 1 + 0.5 * std::sqrt(0.5), 1e-9);
  for (int i = 0; i < 20; ++i) w.Advance(1.0);
  EXPECT_TRUE(w.blocked());
  EXPECT_TRUE(InRoom({w.pose().x, w.pose().y}));
  EXPECT_GT(w.pose().y, 1.6);
}

// The velocity the prefetcher predicts from is what the last step did, blocked parts excluded.
TEST(ViewerWalkState, VelocityIsTheLastStepsMotion) {
  WalkState w = Make(3.9, 1, 0);
  EXPECT_EQ(w.velocity(), geom::Vec2d::Zero());
  w.KeyDown(WalkKey::kBack);
  w.Advance(0.2);
  EXPECT_NEAR(w.velocity().x(), -0.5, 1e-9);
  EXPECT_NEAR(w.velocity().y(), 0.0, 1e-9);
  w.KeyUp(WalkKey::kBack);
  w.KeyDown(WalkKey::kForward);
  w.Advance(1.0);  // into the wall at x = 4: stopped
  EXPECT_TRUE(w.blocked());
  EXPECT_NEAR(w.velocity().norm(), 0.0, 1e-9);
  w.Advance(0);
  EXPECT_EQ(w.velocity(), geom::Vec2d::Zero());
}

TEST(ViewerWalkState, StartOutsideTheRegionIsRefused) {
  ViewerPose p;
  p.x = 10;
  EXPECT_THROW(WalkState(p, WalkOptions{}, InRoom), std::invalid_argument);
  WalkOptions bad;
  bad.min_fov_deg = 0;
  EXPECT_THROW(WalkState(ViewerPose{1, 1}, bad, InRoom), std::invalid_argument);
}

TEST(ViewerWalkState, RecordsThePathAndItRoundTripsThroughCsv) {
  WalkState w = Make(1, 1, 0);
  w.Advance(0.5);  // not recording yet
  w.SetRecording(true);
  w.KeyDown(WalkKey::kForward);
  for (int i = 0; i < 4; ++i) w.Advance(0.25);
  w.SetRecording(false);
  w.Advance(1.0);
  ASSERT_EQ(w.recorded().size(), 5u);
  EXPECT_DOUBLE_EQ(w.recorded().front().t_s, 0.5);
  EXPECT_NEAR(w.recorded().back().pose.x, 1.5, 1e-9);
  const auto file = std::filesystem::path(testing::TempDir()) / "viewer_path.csv";
  ASSERT_TRUE(WritePathCsv(file, w.recorded()).ok());
  auto back = ReadPath(file, 30, 60);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR((*back)[i].t_s, w.recorded()[i].t_s, 1e-9);
    EXPECT_NEAR((*back)[i].pose.x, w.recorded()[i].pose.x, 1e-9);
    EXPECT_NEAR((*back)[i].pose.fov_deg, w.recorded()[i].pose.fov_deg, 1e-9);
  }
}

TEST(ViewerPathFiles, CsvErrorsNameLineAndField) {
  const std::string h = "t_s,x,y,yaw_deg,pitch_deg,fov_deg\n";
  auto r = ParsePathCsv("t,x\n", "p.csv");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("p.csv:1"), std::string::npos) << r.status().message();
  r = ParsePathCsv(h + "0,1,2,3,0,60\n1,1,zz,3,0,60\n", "p.csv");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("p.csv:3: field y"), std::string::npos)
      << r.status().message();
  r = ParsePathCsv(h + "1,1,2,3,0,60\n0,1,2,3,0,60\n", "p.csv");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("t_s"), std::string::npos);
  r = ParsePathCsv(h + "0,1,2,3,0,190\n", "p.csv");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("fov_deg"), std::string::npos);
  r = ParsePathCsv(h + "0,1,2,3,0\n", "p.csv");
  EXPECT_FALSE(r.ok());
  r = ParsePathCsv(h + "0,1,2,3,0,60,7\n", "p.csv");
  EXPECT_FALSE(r.ok());
  r = ParsePathCsv(h, "p.csv");
  EXPECT_FALSE(r.ok());  // no samples
}

TEST(ViewerPathFiles, YamlWalkPathIsSampledAlongThePolyline) {
  auto r = ParsePathYaml("walk_path:\n  speed: 0.5\n  points: [[0, 0], [1, 0], [1, 1]]\n", "w.yaml",
                         10, 70);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // 2 m at 0.5 m/s and 10 fps: 0.05 m apart, 41 samples.
  ASSERT_EQ(r->size(), 41u);
  EXPECT_NEAR((*r)[20].pose.x, 1.0, 1e-9);
  EXPECT_NEAR((*r)[20].pose.y, 0.0, 1e-9);
  EXPECT_NEAR((*r)[30].pose.y, 0.5, 1e-9);
  EXPECT_NEAR((*r)[30].pose.yaw_deg, 90, 1e-9);
  EXPECT_NEAR((*r)[40].t_s, 4.0, 1e-9);
  EXPECT_DOUBLE_EQ((*r)[5].pose.fov_deg, 70);
  for (std::size_t i = 1; i < r->size(); ++i)
    EXPECT_NEAR(((*r)[i].pose.x - (*r)[i - 1].pose.x) + ((*r)[i].pose.y - (*r)[i - 1].pose.y), 0.05,
                1e-9);
  auto bad = ParsePathYaml("walk_path:\n  points: [[0, 0], [1]]\n", "w.yaml", 10, 70);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("walk_path.points[1]"), std::string::npos)
      << bad.status().message();
  bad = ParsePathYaml("walk_path: [1, 2", "w.yaml", 10, 70);
  EXPECT_FALSE(bad.ok());
  bad =
      ParsePathYaml("walk_path:\n  speed: 1e-9\n  points: [[0, 0], [100, 0]]\n", "w.yaml", 30, 60);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("million"), std::string::npos);
}

// A path without pitch (a polyline, or a CSV without the column) gets the caller's pitch; one
// with it keeps its own.
TEST(ViewerPathFiles, MissingPitchIsTheCallersPitch) {
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / ("viewer_pitch-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "p.yaml") << "format_version: 1\npoints: [[0, 0], [1, 0]]\n";
    std::ofstream(dir / "t.csv") << "t_s,x,y,yaw_deg,pitch_deg,fov_deg\n0,0,0,0,5,60\n";
  }
  auto poly = ReadPath(dir / "p.yaml", 10, 60, -20);
  ASSERT_TRUE(poly.ok()) << poly.status().ToString();
  for (const PathSample& s : *poly) EXPECT_DOUBLE_EQ(s.pose.pitch_deg, -20);
  auto timed = ReadPath(dir / "t.csv", 10, 60, -20);
  ASSERT_TRUE(timed.ok()) << timed.status().ToString();
  EXPECT_DOUBLE_EQ(timed->at(0).pose.pitch_deg, 5);
  EXPECT_FALSE(ReadPath(dir / "p.yaml", 10, 60, 90).ok());
  std::filesystem::remove_all(dir);
}

TEST(ViewerScript, ParsesAndDrivesTheState) {
  auto s = ParseScript(
      "# walk two seconds forward, turn\n0 down forward\n0 record on\n50 up forward\n"
      "50 drag -50 0\n51 wheel 1\n52 speed 1\n60 record off\n",
      "walk.script");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->size(), 7u);
  WalkState w = Make(1, 1, 0);
  for (std::int64_t f = 0; f < 70; ++f) {
    ApplyScript(*s, f, w);
    w.Advance(0.02);
  }
  EXPECT_NEAR(w.pose().x, 1.5, 1e-9);  // 50 frames of 20 ms at 0.5 m/s
  EXPECT_NEAR(w.pose().yaw_deg, 10, 1e-9);
  EXPECT_DOUBLE_EQ(w.pose().fov_deg, 55);
  EXPECT_NEAR(w.speed_m_s(), 0.625, 1e-12);
  EXPECT_FALSE(w.recording());
  EXPECT_EQ(w.recorded().size(), 61u);  // frames 0..60 (on at 0, off at 60)
}

TEST(ViewerScript, ErrorsNameTheLine) {
  for (const char* bad :
       {"x down forward", "1 down sideways", "1 drag 3", "2 fly", "3 record maybe",
        "5 down forward\n4 up forward", "1 speed 0.5", "-1 wheel 1"}) {
    auto s = ParseScript(bad, "s.txt");
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.status().message().find("s.txt:"), std::string::npos) << s.status().message();
  }
}

}  // namespace
}  // namespace soi::viewer
