// Scripted motion (benchmark mode) and spare drives on the bus: the script file's errors name
// file:line, the true pose follows the script while drive commands move nothing, the encoders
// and speed registers report the wheel motion the script implies, and faults address one drive.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "soi/hw_sim/world/world.hpp"

namespace soi::sim {
namespace {

using namespace zlac;
constexpr double kPi = std::numbers::pi;
constexpr std::int64_t kMs = kNanosPerMilli;

scene::Scene Room() {
  auto s = scene::ParseScene(R"(
format_version: 1
name: room
materials:
  white: {diffuse: [1, 1, 1]}
rooms:
  - floor: [[0, 0], [6, 0], [6, 4], [0, 4]]
    walls: {height: 2.5, material: white}
    floor_material: white
    ceiling_material: white
walk_path:
  speed: 0.5
  points: [[1, 1], [3, 1], [3, 3]]
)",
                             "room.yaml", false);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.value();
}

std::string ScriptError(const std::string& text) {
  auto s = MotionScript::Parse(text, "path.txt");
  EXPECT_FALSE(s.ok()) << text;
  return s.ok() ? "" : s.status().message();
}

TEST(MotionScript, BadLinesNameFileLineAndField) {
  EXPECT_EQ(ScriptError("0 1 1 0\n1 2 1 0 5\n"),
            "path.txt:2: expected 4 fields 't x y theta_deg', got 5");
  EXPECT_EQ(ScriptError("# header\n\n0 1 1 0\n1 2 abc 0\n"),
            "path.txt:4: y: expected a number, got 'abc'");
  EXPECT_EQ(ScriptError("0 1 1 0\n2 2 1 0\n2 3 1 0\n"),
            "path.txt:3: t: 2 s is not after the previous line's time");
  EXPECT_EQ(ScriptError("-1 1 1 0\n"), "path.txt:1: t: expected seconds in [0, 1e6], got '-1'");
  EXPECT_EQ(ScriptError("0 1 1 nan\n"), "path.txt:1: theta: expected a number, got 'nan'");
  EXPECT_EQ(ScriptError("# nothing\n"), "path.txt: no poses (expected lines 't x y theta_deg')");
  auto missing = MotionScript::LoadFile("no-such-dir/path.txt");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no-such-dir/path.txt"), std::string::npos);
}

TEST(MotionScript, InterpolatesAndTurnsTheShortWay) {
  auto s = MotionScript::Parse("0 0 0 170  # comment\n2 2 4 -170\n", "p");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const geom::SE2d mid = s->At(1'000'000'000);
  EXPECT_DOUBLE_EQ(mid.x, 1.0);
  EXPECT_DOUBLE_EQ(mid.y, 2.0);
  EXPECT_NEAR(std::remainder(mid.theta - kPi, 2 * kPi), 0.0, 1e-12);  // through 180, not 0
  EXPECT_DOUBLE_EQ(s->At(-5).x, 0.0);
  EXPECT_DOUBLE_EQ(s->At(9'000'000'000).x, 2.0);
}

TEST(MotionScript, WalkPathAtItsSpeedTurningAtCorners) {
  auto s = MotionScript::FromWalkPath(Room());
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  // 2 m at 0.5 m/s, a quarter turn at kWalkTurnRateRadS, 2 m more.
  const double turn_s = (kPi / 2) / MotionScript::kWalkTurnRateRadS;
  EXPECT_NEAR(static_cast<double>(s->end_ns()) * 1e-9, 8.0 + turn_s, 1e-6);
  const geom::SE2d half = s->At(2'000'000'000);
  EXPECT_NEAR(half.x, 2.0, 1e-9);
  EXPECT_NEAR(half.y, 1.0, 1e-9);
  const geom::SE2d end = s->At(s->end_ns());
  EXPECT_NEAR(end.x, 3.0, 1e-9);
  EXPECT_NEAR(end.y, 3.0, 1e-9);
  EXPECT_NEAR(end.theta, kPi / 2, 1e-9);
  scene::Scene bare = Room();
  bare.walk_path.reset();
  EXPECT_FALSE(MotionScript::FromWalkPath(bare).ok());
}

TEST(ScriptedWorld, TruePoseFollowsTheScriptAndTheWheelsAgree) {
  WorldOptions o;
  o.lockstep = true;
  o.script = std::make_shared<const MotionScript>(
      MotionScript::Parse("0 1 1 0\n2 2 1 0\n3 2 1 90\n", "p").value());
  auto w = World::Create(Room(), o);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  World& world = **w;
  EXPECT_TRUE(world.scripted());
  // A drive command to spin fast is answered but moves nothing.
  Zlac8015d& d = world.drive();
  const std::int64_t t0 = world.clock().NowNs();
  ASSERT_EQ(d.WriteSingle(t0, kOperatingMode, 3), ModbusException::kNone);
  ASSERT_EQ(d.WriteSingle(t0, kControlWord, kCmdEnable), ModbusException::kNone);
  const uint16_t v[2] = {200, 200};
  ASSERT_EQ(d.WriteMultiple(t0, kTargetSpeedLeft, v), ModbusException::kNone);
  world.AdvanceTo(1000 * kMs);
  TruthSample s = world.Truth();
  EXPECT_NEAR(s.cart.x, 1.5, 1e-12);
  EXPECT_NEAR(s.cart.y, 1.0, 1e-12);
  EXPECT_NEAR(s.cart.theta, 0.0, 1e-12);
  // 0.5 m/s straight: both wheels at v / r, left +rpm and right -rpm on the registers.
  const double r = 0.5 * o.geometry.wheel_diameter_m;
  const double rpm = 0.5 / r * 60.0 / (2 * kPi);
  uint16_t speed[2];
  ASSERT_EQ(d.ReadHolding(world.clock().NowNs(), kActualSpeedLeft, speed), ModbusException::kNone);
  EXPECT_NEAR(static_cast<int16_t>(speed[0]) / 10.0, rpm, 0.06);
  EXPECT_NEAR(static_cast<int16_t>(speed[1]) / 10.0, -rpm, 0.06);
  EXPECT_NEAR(s.left_wheel_rad, 0.5 / r, 1e-9);
  EXPECT_NEAR(s.right_wheel_rad, 0.5 / r, 1e-9);
  uint16_t enc[2];
  ASSERT_EQ(d.ReadHolding(world.clock().NowNs(), kEncoderLeftHigh, enc), ModbusException::kNone);
  const auto counts = static_cast<int32_t>(static_cast<uint32_t>(enc[0]) << 16 | enc[1]);
  EXPECT_NEAR(counts, 0.5 / r / (2 * kPi) * o.drive.counts_per_revolution, 1.0);
  // The turn in place: wheels opposite, by track / 2 * angle each.
  world.AdvanceTo(3000 * kMs);
  s = world.Truth();
  EXPECT_NEAR(s.cart.theta, kPi / 2, 1e-9);
  EXPECT_NEAR(s.left_wheel_rad - s.right_wheel_rad, -(kPi / 2) * o.geometry.track_width_m / r,
              1e-9);
  // After the script the cart stands at its last pose.
  world.AdvanceTo(4000 * kMs);
  EXPECT_NEAR(world.Truth().cart.x, 2.0, 1e-12);
  EXPECT_NEAR(world.Truth().cart.theta, kPi / 2, 1e-9);
}

TEST(SpareDrives, EachIdHasItsOwnRegistersAndFaults) {
  WorldOptions o;
  o.lockstep = true;
  o.spare_drive_ids = {2};
  auto w = World::Create(Room(), o);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  World& world = **w;
  EXPECT_EQ(world.drive_slave_ids(), (std::vector<int>{1, 2}));
  Zlac8015d* spare = world.drive_at(2);
  ASSERT_NE(spare, nullptr);
  EXPECT_EQ(world.drive_at(1), &world.drive());
  EXPECT_EQ(world.drive_at(3), nullptr);
  // The spare's watchdog is its own: armed on id 2 only, it trips there.
  ASSERT_EQ(spare->WriteSingle(world.clock().NowNs(), kCommOfflineMs, 100), ModbusException::kNone);
  world.AdvanceTo(500 * kMs);
  EXPECT_TRUE(spare->watchdog_tripped());
  EXPECT_FALSE(world.drive().watchdog_tripped());
  // A fault on id 2 latches there only; an unknown id is refused.
  ASSERT_TRUE(world.Inject("failure drive fault left 4 id 2").ok());
  uint16_t f[1];
  ASSERT_EQ(spare->ReadHolding(world.clock().NowNs(), kFaultLeft, f), ModbusException::kNone);
  EXPECT_EQ(f[0], 4);
  ASSERT_EQ(world.drive().ReadHolding(world.clock().NowNs(), kFaultLeft, f),
            ModbusException::kNone);
  EXPECT_EQ(f[0], 0);
  const Status bad = world.Inject("failure drive off id 3");
  EXPECT_EQ(bad.code(), StatusCode::kNotFound);
  EXPECT_NE(bad.message().find("the drives are id 1, 2"), std::string::npos) << bad.message();
  // Killing the spare leaves the cart's drive answering.
  ASSERT_TRUE(world.Inject("failure drive dead id 2").ok());
  EXPECT_TRUE(world.drive_answering());
  ASSERT_TRUE(world.Inject("failure drive off").ok());
  EXPECT_FALSE(world.drive_answering());
  // A slave id taken twice is refused.
  WorldOptions twice;
  twice.spare_drive_ids = {1};
  EXPECT_FALSE(World::Create(Room(), twice).ok());
}

}  // namespace
}  // namespace soi::sim
