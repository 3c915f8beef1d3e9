// The simulated world in lockstep: Modbus register writes through the drive model move the true
// pose as the physics says, the watchdog stops the wheels, collisions fire bumpers, every fault
// kind changes what it should, and the truth history interpolates.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include "soi/hw_sim/world/world.hpp"

namespace soi::sim {
namespace {

using hal::InputLine;
using namespace zlac;

constexpr double kPi = std::numbers::pi;
constexpr std::int64_t kMs = kNanosPerMilli;

// A 4 m x 3 m room with a 0.4 m box standing at (1, 2.5).
scene::Scene TestScene() {
  auto s = scene::ParseScene(R"(
format_version: 1
name: box_room
materials:
  white: {diffuse: [1, 1, 1]}
rooms:
  - floor: [[0, 0], [4, 0], [4, 3], [0, 3]]
    walls: {height: 2.5, material: white}
    floor_material: white
    ceiling_material: white
objects:
  - {name: crate, shape: box, position: [1, 2.5, 0], size: [0.4, 0.4, 0.5], material: white}
walk_path:
  points: [[1, 1], [3, 1]]
)",
                             "box_room.yaml", false);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.value();
}

std::unique_ptr<World> MakeWorld(geom::SE2d start, WorldOptions o = {}) {
  o.lockstep = true;
  o.start = start;
  auto w = World::Create(TestScene(), o);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

// What the cart's drive client does at enable time, through the drive's Modbus entry points
// stamped with the world's clock (the same calls the Modbus server makes).
void Enable(World& w, uint16_t ramp_ms) {
  const std::int64_t t = w.clock().NowNs();
  Zlac8015d& d = w.drive();
  ASSERT_EQ(d.WriteSingle(t, kOperatingMode, 3), ModbusException::kNone);
  const uint16_t ramps[4] = {ramp_ms, ramp_ms, ramp_ms, ramp_ms};
  ASSERT_EQ(d.WriteMultiple(t, kAccelTimeLeft, ramps), ModbusException::kNone);
  ASSERT_EQ(d.WriteSingle(t, kControlWord, kCmdEnable), ModbusException::kNone);
}

void SetSpeeds(World& w, int left, int right) {
  const uint16_t v[2] = {static_cast<uint16_t>(static_cast<int16_t>(left)),
                         static_cast<uint16_t>(static_cast<int16_t>(right))};
  ASSERT_EQ(w.drive().WriteMultiple(w.clock().NowNs(), kTargetSpeedLeft, v),
            ModbusException::kNone);
}

int32_t Encoder(World& w, uint16_t high) {
  uint16_t r[2];
  EXPECT_EQ(w.drive().ReadHolding(w.clock().NowNs(), high, r), ModbusException::kNone);
  return static_cast<int32_t>(static_cast<uint32_t>(r[0]) << 16 | r[1]);
}

uint16_t Register(World& w, uint16_t address) {
  uint16_t r[1];
  EXPECT_EQ(w.drive().ReadHolding(w.clock().NowNs(), address, r), ModbusException::kNone);
  return r[0];
}

const double kWheelCircumference = kPi * CartGeometry{}.wheel_diameter_m;

TEST(SimWorld, ObstaclesAreWallsAndFootprintEdges) {
  auto w = MakeWorld({1, 1, 0});
  EXPECT_EQ(w->obstacle_count(), 4u + 4u);
}

TEST(SimWorld, DefaultStartIsTheWalkPathHeadingToItsSecondPoint) {
  WorldOptions o;
  o.lockstep = true;
  auto w = World::Create(TestScene(), o);
  ASSERT_TRUE(w.ok());
  EXPECT_DOUBLE_EQ(w.value()->Truth().cart.x, 1.0);
  EXPECT_DOUBLE_EQ(w.value()->Truth().cart.y, 1.0);
  EXPECT_DOUBLE_EQ(w.value()->Truth().cart.theta, 0.0);
}

TEST(SimWorld, StartInsideAWallIsRefused) {
  WorldOptions o;
  o.start = geom::SE2d{0.1, 1.5, 0};
  auto w = World::Create(TestScene(), o);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.status().message().find("overlaps"), std::string::npos) << w.status().message();
}

TEST(SimWorld, ForwardIsLeftPlusRightMinusAndMovesStraight) {
  auto w = MakeWorld({1, 1.5, 0});
  Enable(*w, 0);
  SetSpeeds(*w, 60, -60);  // one wheel revolution a second, forward
  EXPECT_EQ(w->AdvanceTo(1000 * kMs), 1000 * kMs);
  EXPECT_EQ(w->clock().NowNs(), 1000 * kMs);
  const TruthSample t = w->Truth();
  EXPECT_NEAR(t.cart.x, 1.0 + kWheelCircumference, 1e-9);
  EXPECT_NEAR(t.cart.y, 1.5, 1e-12);
  EXPECT_NEAR(t.cart.theta, 0.0, 1e-12);
  EXPECT_NEAR(t.camera.translation().z(), 1.6, 1e-12);
  EXPECT_NEAR(t.camera.translation().x(), t.cart.x, 1e-12);
  // Encoders count motor revolutions: the mirrored right motor counts backward.
  EXPECT_NEAR(Encoder(*w, kEncoderLeftHigh), 4096, 1);
  EXPECT_NEAR(Encoder(*w, kEncoderRightHigh), -4096, 1);
  EXPECT_NEAR(t.left_wheel_rad, 2 * kPi, 1e-9);
  EXPECT_NEAR(t.right_wheel_rad, 2 * kPi, 1e-9);
}

TEST(SimWorld, EqualRawRpmSpinsInPlaceClockwise) {
  auto w = MakeWorld({2, 1.5, 0});
  Enable(*w, 0);
  SetSpeeds(*w, 30, 30);  // left forward, right backward
  w->AdvanceTo(1000 * kMs);
  const TruthSample t = w->Truth();
  const double v = 0.5 * kWheelCircumference;
  const double yaw_rate = -2 * v / CartGeometry{}.track_width_m;
  EXPECT_NEAR(t.cart.theta, yaw_rate, 1e-9);
  EXPECT_NEAR(t.cart.x, 2.0, 1e-9);
  EXPECT_NEAR(t.cart.y, 1.5, 1e-9);
}

TEST(SimWorld, RampedArcMatchesTheRampIntegral) {
  auto w = MakeWorld({1, 1.5, 0});
  Enable(*w, 500);  // 500 ms per 1000 rpm: 60 rpm in 30 ms
  SetSpeeds(*w, 60, -60);
  w->AdvanceTo(1000 * kMs);
  // Distance lost to the ramp: half the ramp time at full speed.
  const double expect = kWheelCircumference * (1.0 - 0.5 * 0.030);
  EXPECT_NEAR(w->Truth().cart.x - 1.0, expect, 1e-3);
}

TEST(SimWorld, WatchdogStopsTheWheelsInSimulatorTime) {
  auto w = MakeWorld({0.5, 1.5, 0});
  Enable(*w, 500);
  ASSERT_EQ(w->drive().WriteSingle(w->clock().NowNs(), kCommOfflineMs, 500),
            ModbusException::kNone);
  SetSpeeds(*w, 100, -100);  // ramps take 50 ms
  const std::int64_t last_request = w->clock().NowNs();
  w->AdvanceTo(last_request + 499 * kMs);
  EXPECT_NEAR(w->Truth().left_rpm, 100.0, 1e-9);
  EXPECT_FALSE(w->drive().watchdog_tripped());
  w->AdvanceTo(last_request + 501 * kMs);
  EXPECT_TRUE(w->drive().watchdog_tripped());
  w->AdvanceTo(last_request + (500 + 50 + 1) * kMs);
  EXPECT_EQ(w->Truth().left_rpm, 0.0);
  EXPECT_EQ(w->Truth().right_rpm, 0.0);
  const double x = w->Truth().cart.x;
  w->AdvanceTo(last_request + 2000 * kMs);
  EXPECT_EQ(w->Truth().cart.x, x);
}

TEST(SimWorld, CollisionFiresTheFrontBumperAndBackingAwayReleasesIt) {
  auto w = MakeWorld({3.0, 1.5, 0});
  const int sub = w->gpio()->Subscribe();
  Enable(*w, 0);
  SetSpeeds(*w, 60, -60);
  w->AdvanceTo(2000 * kMs);
  // The wall is at x = 4; the footprint disc (0.3 m) stops the cart just short of it.
  EXPECT_LE(w->Truth().cart.x, 3.7 + 1e-9);
  EXPECT_GT(w->Truth().cart.x, 3.69);
  EXPECT_TRUE(w->gpio()->input(InputLine::kBumperFront));
  EXPECT_FALSE(w->gpio()->input(InputLine::kBumperRear));
  auto events = w->gpio()->TakeEvents(sub, 0);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].line, InputLine::kBumperFront);
  EXPECT_TRUE(events[0].active);
  // Stamped with the simulator clock at the tick of contact: 0.7 m at 0.518 m/s.
  EXPECT_NEAR(static_cast<double>(events[0].stamp_ns) * 1e-9, 0.7 / kWheelCircumference, 2e-3);
  // Encoders stop while blocked.
  const int32_t enc = Encoder(*w, kEncoderLeftHigh);
  w->AdvanceTo(2100 * kMs);
  EXPECT_EQ(Encoder(*w, kEncoderLeftHigh), enc);

  SetSpeeds(*w, -30, 30);
  w->AdvanceTo(2200 * kMs);
  EXPECT_FALSE(w->gpio()->input(InputLine::kBumperFront));
  EXPECT_LT(w->Truth().cart.x, 3.69);
}

TEST(SimWorld, DriveOffAndOnSwitchTheModbusAnswer) {
  auto w = MakeWorld({1, 1, 0});
  EXPECT_TRUE(w->drive_answering());
  ASSERT_TRUE(w->Inject("failure drive off").ok());
  EXPECT_FALSE(w->drive_answering());
  ASSERT_TRUE(w->Inject("failure drive on id 1").ok());
  EXPECT_TRUE(w->drive_answering());
  const Status s = w->Inject("failure drive off id 7");
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("slave id 7"), std::string::npos) << s.message();
}

TEST(SimWorld, BadFaultTextIsAnErrorNamingTheWord) {
  auto w = MakeWorld({1, 1, 0});
  const Status s = w->Inject("failure drive crc 2");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("word 4"), std::string::npos) << s.message();
}

TEST(SimWorld, FaultBitsShowInTheRegisterAndStopTheWheels) {
  auto w = MakeWorld({1, 1.5, 0});
  Enable(*w, 0);
  SetSpeeds(*w, 60, -60);
  w->AdvanceTo(100 * kMs);
  ASSERT_TRUE(w->Inject("failure drive fault right hall").ok());
  w->AdvanceTo(200 * kMs);
  EXPECT_EQ(Register(*w, kFaultRight), kFaultHall);
  EXPECT_EQ(Register(*w, kFaultLeft), 0);
  EXPECT_EQ(w->Truth().left_rpm, 0.0);
  EXPECT_EQ(w->Truth().right_rpm, 0.0);
}

TEST(SimWorld, SlipBurstMovesTheCartLessThanTheWheelsTurn) {
  auto w = MakeWorld({0.5, 1.5, 0});
  Enable(*w, 0);
  SetSpeeds(*w, 60, -60);
  ASSERT_TRUE(w->Inject("failure wheels slip 0.5 1").ok());
  w->AdvanceTo(1000 * kMs);
  const TruthSample t = w->Truth();
  EXPECT_NEAR(t.left_wheel_rad, 2 * kPi, 1e-6);  // the wheels (and encoders) turned fully
  EXPECT_NEAR(t.cart.x - 0.5, 0.5 * kWheelCircumference, 1e-3);
  w->AdvanceTo(2000 * kMs);  // burst over: full traction again
  EXPECT_NEAR(w->Truth().cart.x - 0.5, 1.5 * kWheelCircumference, 2e-3);
}

TEST(SimWorld, CameraFaultsDecideFrameFates) {
  auto w = MakeWorld({1, 1, 0});
  EXPECT_EQ(w->NextFrameFate(0), FrameFate::kDeliver);
  ASSERT_TRUE(w->Inject("failure camera stall 0.5").ok());
  EXPECT_EQ(w->NextFrameFate(100 * kMs), FrameFate::kStalled);
  w->AdvanceTo(600 * kMs);
  EXPECT_EQ(w->NextFrameFate(600 * kMs), FrameFate::kDeliver);
  ASSERT_TRUE(w->Inject("failure camera drop 1").ok());
  EXPECT_EQ(w->NextFrameFate(600 * kMs), FrameFate::kDrop);
  ASSERT_TRUE(w->Inject("failure camera ok").ok());
  ASSERT_TRUE(w->Inject("failure camera black 0.5").ok());
  int black = 0;
  for (int i = 0; i < 1000; ++i) black += w->NextFrameFate(600 * kMs) == FrameFate::kBlack;
  EXPECT_GT(black, 400);
  EXPECT_LT(black, 600);
  ASSERT_TRUE(w->Inject("failure camera ok").ok());
  ASSERT_TRUE(w->Inject("failure camera garbage 0.3").ok());
  int garbage = 0;
  for (int i = 0; i < 1000; ++i) garbage += w->NextFrameFate(600 * kMs) == FrameFate::kGarbage;
  EXPECT_GT(garbage, 230);
  EXPECT_LT(garbage, 370);
  ASSERT_TRUE(w->Inject("failure camera ok").ok());
  EXPECT_EQ(w->NextFrameFate(600 * kMs), FrameFate::kDeliver);
}

TEST(SimWorld, EstopAndBumperFaultsDriveTheGpioInputs) {
  auto w = MakeWorld({1, 1, 0});
  const int sub = w->gpio()->Subscribe();
  w->AdvanceTo(10 * kMs);
  ASSERT_TRUE(w->Inject("failure estop press").ok());
  EXPECT_TRUE(w->gpio()->input(InputLine::kEstop));
  ASSERT_TRUE(w->Inject("failure bumper rear hit").ok());
  w->AdvanceTo(20 * kMs);  // a physics tick without contact must not clear an injected hit
  EXPECT_TRUE(w->gpio()->input(InputLine::kBumperRear));
  ASSERT_TRUE(w->Inject("failure bumper rear release").ok());
  ASSERT_TRUE(w->Inject("failure estop release").ok());
  EXPECT_FALSE(w->gpio()->input(InputLine::kEstop));
  EXPECT_FALSE(w->gpio()->input(InputLine::kBumperRear));
  const auto events = w->gpio()->TakeEvents(sub, 0);
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0].line, InputLine::kEstop);
  EXPECT_TRUE(events[0].active);
  EXPECT_EQ(events[0].stamp_ns, 10 * kMs);
  EXPECT_EQ(events[1].line, InputLine::kBumperRear);
  EXPECT_FALSE(events[3].active);
}

TEST(SimWorld, BatteryLowLowersTheBusVoltage) {
  auto w = MakeWorld({1, 1, 0});
  w->AdvanceTo(100 * kMs);
  const uint16_t full = Register(*w, kBusVoltage);
  EXPECT_NEAR(full / 100.0, 25.2, 0.1);
  ASSERT_TRUE(w->Inject("failure battery low 0.2").ok());
  w->AdvanceTo(300 * kMs);  // through the bus filter
  const double v = Register(*w, kBusVoltage) / 100.0;
  EXPECT_NEAR(v, 19.5 + 0.2 * (25.2 - 19.5), 0.05);
}

TEST(SimWorld, DiskFullIsAFlag) {
  auto w = MakeWorld({1, 1, 0});
  EXPECT_FALSE(w->disk().full);
  ASSERT_TRUE(w->Inject("failure disk full").ok());
  EXPECT_TRUE(w->disk().full);
}

TEST(SimWorld, PowerLossHandsTheCartsToTheHandlerAndStopsTime) {
  auto w = MakeWorld({1, 1, 0});
  std::vector<int> killed;
  w->SetPowerLossHandler([&](const std::vector<int>& pids) { killed = pids; });
  w->RegisterCartProcess(4242);
  w->RegisterCartProcess(4242);
  w->RegisterCartProcess(77);
  ASSERT_TRUE(w->Inject("failure power loss at 0.25").ok());
  EXPECT_EQ(w->AdvanceTo(1000 * kMs), 250 * kMs - kMs);
  EXPECT_TRUE(w->power_lost());
  EXPECT_EQ(killed, (std::vector<int>{4242, 77}));
  EXPECT_FALSE(w->Inject("failure estop press").ok());
}

TEST(SimWorld, ScheduledFaultsApplyAtTheirTickInOrder) {
  auto w = MakeWorld({1, 1, 0});
  ASSERT_TRUE(w->Inject("failure estop release at 0.3").ok());
  ASSERT_TRUE(w->Inject("failure estop press at 0.2").ok());
  EXPECT_EQ(w->pending_faults(), 2u);
  const int sub = w->gpio()->Subscribe();
  w->AdvanceTo(199 * kMs);
  EXPECT_FALSE(w->gpio()->input(InputLine::kEstop));
  w->AdvanceTo(200 * kMs);
  EXPECT_TRUE(w->gpio()->input(InputLine::kEstop));
  w->AdvanceTo(400 * kMs);
  EXPECT_FALSE(w->gpio()->input(InputLine::kEstop));
  EXPECT_EQ(w->pending_faults(), 0u);
  const auto events = w->gpio()->TakeEvents(sub, 0);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].stamp_ns, 200 * kMs);
  EXPECT_EQ(events[1].stamp_ns, 300 * kMs);
}

TEST(SimWorld, TruthAtInterpolatesTheHistory) {
  auto w = MakeWorld({1, 1.5, 0});
  Enable(*w, 0);
  SetSpeeds(*w, 60, -60);
  w->AdvanceTo(1000 * kMs);
  for (std::int64_t t : {0 * kMs, 1 * kMs, 333 * kMs, 502 * kMs, 999 * kMs, 1000 * kMs}) {
    auto s = w->TruthAt(t);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    // Constant speed from the first tick on (instant ramp).
    const double x =
        1.0 + kWheelCircumference * static_cast<double>(std::max<std::int64_t>(t, 0)) * 1e-9;
    EXPECT_NEAR(s->cart.x, x, 1e-9) << t;
    EXPECT_NEAR(s->camera.translation().x(), x, 1e-9) << t;
  }
  EXPECT_EQ(w->TruthAt(1001 * kMs).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(w->TruthAt(-1).status().code(), StatusCode::kNotFound);
}

TEST(SimWorld, TruthLogWritesCsvAndJsonLines) {
  const auto dir = std::filesystem::temp_directory_path() / "soi-sim-world-test";
  std::filesystem::create_directories(dir);
  for (const std::string ext : {".csv", ".jsonl"}) {
    auto w = MakeWorld({1, 1.5, 0});
    const std::string path = (dir / ("truth" + ext)).string();
    ASSERT_TRUE(w->OpenTruthLog(path).ok());
    w->AdvanceTo(100 * kMs);
    w->CloseTruthLog();
    std::ifstream in(path);
    std::string first;
    std::getline(in, first);
    int lines = 1;
    for (std::string l; std::getline(in, l);) ++lines;
    if (ext == ".csv") {
      EXPECT_EQ(first.rfind("t_s,x,y,theta", 0), 0u);
      EXPECT_EQ(lines, 1 + 21);  // header + t = 0, 5, ..., 100 ms
    } else {
      EXPECT_EQ(first.rfind("{\"t\":0,\"cart\":[1,1.5,0]", 0), 0u) << first;
      EXPECT_EQ(lines, 21);
    }
  }
  std::filesystem::remove_all(dir);
  auto w = MakeWorld({1, 1.5, 0});
  EXPECT_FALSE(w->OpenTruthLog((dir / "no" / "such" / "dir.csv").string()).ok());
}

}  // namespace
}  // namespace soi::sim
