// The cart's ZLAC8015D backend against the simulated drive on real wires: Modbus TCP on
// loopback and Modbus RTU on the simulator's pty. The drive model and the server run on a
// ManualClock shared with the backend, so the drive's watchdog and ramps run in model time.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>

#include "soi/cart/drive/zlac8015d_drive.hpp"
#include "soi/hw_sim/modbus_server.hpp"
#include "temp_path.hpp"

namespace soi::cart::drive {
namespace {

namespace zlac = sim::zlac;
using sim::Wheel;
constexpr std::int64_t kMs = kNanosPerMilli;

bool Contains(const Status& s, const std::string& text) {
  return s.message().find(text) != std::string::npos;
}

// Advances the shared clock whenever the backend sleeps on it (the wait for the wheels to stop
// in Deactivate), the way the simulator's lockstep loop does.
class Stepper {
 public:
  explicit Stepper(ManualClock& clock)
      : thread_([this, &clock] {
          while (!stop_) {
            if (clock.WaitForSleepers(1, std::chrono::milliseconds(5)))
              clock.AdvanceToNextDeadline();
          }
        }) {}
  ~Stepper() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class DriveTest : public ::testing::TestWithParam<std::string> {
 protected:
  bool tcp() const { return GetParam() == "tcp"; }

  void StartServer(sim::DriveParams params = {}) {
    model_ = std::make_unique<sim::Zlac8015d>(params);
    server_ = std::make_unique<sim::ModbusDriveServer>(clock_);
    ASSERT_TRUE(server_->AddDrive(1, model_.get()).ok());
    if (tcp()) {
      ASSERT_TRUE(server_->StartTcp("127.0.0.1", 0).ok());
    } else {
      link_ = sim::hil::TempPath("soi-cart-drive");
      const Status s = server_->StartRtu({link_, 115200, false});
      ASSERT_TRUE(s.ok()) << s.ToString();
    }
  }

  Zlac8015dOptions Options() const {
    Zlac8015dOptions o;
    if (tcp()) {
      o.transport = ModbusTransport::kTcp;
      o.host = "127.0.0.1";
      o.port = server_->tcp_port();
    } else {
      o.transport = ModbusTransport::kRtu;
      o.device = link_;
    }
    o.response_timeout_ms = 100;
    return o;
  }

  void Up(const Zlac8015dOptions& o) {
    drive_ = std::make_unique<Zlac8015dDrive>(o, clock_);
    Status s = drive_->Configure();
    ASSERT_TRUE(s.ok()) << s.ToString();
    s = drive_->Activate();
    ASSERT_TRUE(s.ok()) << s.ToString();
  }

  // A register as the model holds it (a request to the model, stamped now).
  std::uint16_t Reg(std::uint16_t address) {
    std::uint16_t v = 0xDEAD;
    EXPECT_EQ(model_->ReadHolding(clock_.NowNs(), address, std::span<std::uint16_t>(&v, 1)),
              sim::ModbusException::kNone);
    return v;
  }
  std::int16_t SignedReg(std::uint16_t address) { return static_cast<std::int16_t>(Reg(address)); }

  // One control-loop cycle: time moves, then Write and Read, as the daemon does.
  hal::DriveFeedback Cycle(const hal::WheelSpeeds& cmd, std::int64_t dt_ns) {
    clock_.AdvanceBy(dt_ns);
    hal::DriveFeedback fb;
    Status s = drive_->Write(cmd);
    EXPECT_TRUE(s.ok()) << s.ToString();
    s = drive_->Read(&fb);
    EXPECT_TRUE(s.ok()) << s.ToString();
    return fb;
  }

  void TearDown() override {
    drive_.reset();
    if (server_) server_->Stop();
  }

  ManualClock clock_{1'000 * kMs};
  std::unique_ptr<sim::Zlac8015d> model_;
  std::unique_ptr<sim::ModbusDriveServer> server_;
  std::unique_ptr<Zlac8015dDrive> drive_;
  std::string link_;
};

TEST_P(DriveTest, BringUpWritesWatchdogRampsModeAndEnables) {
  StartServer();
  // Leave the model somewhere else first, so the bring-up has to write every register.
  ASSERT_EQ(model_->WriteSingle(clock_.NowNs(), zlac::kOperatingMode, 1),
            sim::ModbusException::kNone);
  model_->RaiseFault(Wheel::kLeft, zlac::kFaultOverload);  // a stale alarm from before
  Zlac8015dOptions o = Options();
  o.drive.watchdog_ms = 400;
  o.drive.accel_ms = 250;
  o.drive.decel_ms = 350;
  Up(o);
  EXPECT_EQ(Reg(zlac::kCommOfflineMs), 400);
  EXPECT_EQ(Reg(zlac::kAccelTimeLeft), 250);
  EXPECT_EQ(Reg(zlac::kAccelTimeRight), 250);
  EXPECT_EQ(Reg(zlac::kDecelTimeLeft), 350);
  EXPECT_EQ(Reg(zlac::kDecelTimeRight), 350);
  EXPECT_EQ(Reg(zlac::kOperatingMode), 3);
  EXPECT_EQ(Reg(zlac::kFaultLeft), 0);  // alarm cleared
  EXPECT_EQ(Reg(zlac::kControlWord), zlac::kCmdEnable);
  EXPECT_EQ(Reg(zlac::kTargetSpeedLeft), 0);
  EXPECT_EQ(Reg(zlac::kTargetSpeedRight), 0);
  EXPECT_TRUE(model_->output(Wheel::kLeft).enabled);
  EXPECT_TRUE(drive_->latched_fault().ok());
  EXPECT_TRUE(drive_->warnings().empty()) << drive_->warnings().front();
  EXPECT_EQ(drive_->name(), tcp() ? "zlac8015d:tcp:127.0.0.1:" + std::to_string(o.port) + "@1"
                                  : "zlac8015d:" + link_ + "@1");
}

TEST_P(DriveTest, WriteLandsInBothTargetsWithTheRightMirrored) {
  StartServer();
  Up(Options());
  // 2 rad/s = 19.10 rpm, 3 rad/s = 28.65 rpm; the right motor turns the other way.
  ASSERT_TRUE(drive_->Write({2.0, 3.0}).ok());
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 19);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), -29);
  ASSERT_TRUE(drive_->Write({-2.0, -3.0}).ok());
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), -19);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), 29);
  // Clamped at max_wheel_rad_s (10 rad/s = 95.49 rpm).
  ASSERT_TRUE(drive_->Write({100.0, 100.0}).ok());
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 95);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), -95);
  // A NaN stops both wheels and is reported.
  const Status nan = drive_->Write({std::nan(""), 1.0});
  EXPECT_EQ(nan.code(), StatusCode::kInvalidArgument) << nan.ToString();
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 0);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), 0);
}

TEST_P(DriveTest, UnmirroredRightMotorKeepsTheSign) {
  StartServer();
  Zlac8015dOptions o = Options();
  o.right_mirrored = false;
  Up(o);
  ASSERT_TRUE(drive_->Write({2.0, 3.0}).ok());
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), 29);
}

TEST_P(DriveTest, FeedbackConvertsCountsAndSpeeds) {
  StartServer();
  Zlac8015dOptions o = Options();
  o.drive.accel_ms = 0;  // instantaneous, so the encoders integrate a known speed
  Up(o);
  // Left 60 rpm (1 rev/s), right 30 rpm forward (the motor at -30 rpm).
  const hal::WheelSpeeds cmd{RpmToRadPerSec(60), RpmToRadPerSec(30)};
  hal::DriveFeedback fb;
  for (int i = 0; i < 20; ++i) fb = Cycle(cmd, 100 * kMs);  // 2 s after the first write
  EXPECT_EQ(fb.stamp_ns, clock_.NowNs());  // the injected clock stamps the feedback
  EXPECT_NEAR(fb.speed.left, 2 * kPi, 1e-9);
  EXPECT_NEAR(fb.speed.right, kPi, 1e-9);
  EXPECT_DOUBLE_EQ(fb.speed.left, RpmToRadPerSec(SignedReg(zlac::kActualSpeedLeft) * 0.1));
  // Cycle 0 wrote at t0 + 100 ms and the last read was at t0 + 2000 ms: 1.9 s of travel.
  EXPECT_NEAR(fb.left_counts, 1.9 * 4096, 2);
  EXPECT_NEAR(fb.right_counts, -0.95 * 4096, 2);  // raw motor counts, mirrored
  EXPECT_NEAR(fb.left_angle_rad, 2 * kPi * 1.9, 2 * 2 * kPi / 4096);
  EXPECT_NEAR(fb.right_angle_rad, 2 * kPi * 0.95, 2 * 2 * kPi / 4096);
  EXPECT_EQ(fb.left_faults, 0);
  EXPECT_TRUE(fb.enabled);
  EXPECT_GT(fb.left_current, 0.3);  // idle plus running current
  EXPECT_NEAR(fb.bus_voltage, 25.2, 0.5);
}

TEST_P(DriveTest, EncoderAnglesAccumulateAcrossInt32Wrap) {
  sim::DriveParams p;
  p.counts_per_revolution = 1 << 24;  // 2^31 counts every 128 revolutions
  StartServer(p);
  Zlac8015dOptions o = Options();
  o.drive.counts_per_revolution = 1 << 24;
  o.drive.accel_ms = 0;
  o.drive.max_wheel_rad_s = 400;
  Up(o);
  const hal::WheelSpeeds cmd{RpmToRadPerSec(3000), RpmToRadPerSec(3000)};  // 50 rev/s
  hal::DriveFeedback fb;
  for (int i = 0; i < 81; ++i) fb = Cycle(cmd, 100 * kMs);
  // 8 s of travel at 50 rev/s: 400 revolutions, 6.7e9 counts; the int32 register wrapped
  // twice (at 2^31 and 2^31 + 2^32) on each side.
  EXPECT_GT(fb.left_counts, (std::int64_t{1} << 31) + (std::int64_t{1} << 32));
  EXPECT_LT(fb.right_counts, -(std::int64_t{1} << 31) - (std::int64_t{1} << 32));
  EXPECT_NEAR(fb.left_angle_rad, 2 * kPi * 400, 1e-3);
  EXPECT_NEAR(fb.right_angle_rad, 2 * kPi * 400, 1e-3);
}

TEST_P(DriveTest, DeadDriveLatchesNamingTheRegisterAndStopsBothWheels) {
  StartServer();
  Up(Options());
  Cycle({5.0, 5.0}, 50 * kMs);
  ASSERT_EQ(SignedReg(zlac::kTargetSpeedLeft), 48);
  server_->SetAnswering(1, false);
  const Status w = drive_->Write({5.0, 5.0});
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.code(), StatusCode::kTimeout) << w.ToString();
  EXPECT_TRUE(Contains(w, "slave id 1")) << w.ToString();
  EXPECT_TRUE(Contains(w, "FC16 write 0x2088..0x2089")) << w.ToString();
  EXPECT_TRUE(Contains(w, "timed out")) << w.ToString();
  EXPECT_TRUE(Contains(w, tcp() ? "tcp:127.0.0.1:" : link_)) << w.ToString();
  EXPECT_EQ(drive_->latched_fault().message(), w.message());
  // Refused while latched, and the reads keep failing while the drive is away.
  const Status refused = drive_->Write({1.0, 1.0});
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition) << refused.ToString();
  hal::DriveFeedback fb;
  const Status r = drive_->Read(&fb);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r, "FC03 read 0x20A5..0x20AE")) << r.ToString();
  // The drive answers again: the next call's stop reaches it before the watchdog could have
  // (the clock has not moved).
  server_->SetAnswering(1, true);
  ASSERT_TRUE(drive_->Read(&fb).ok());
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 0);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), 0);
  EXPECT_FALSE(model_->watchdog_tripped());
  EXPECT_EQ(drive_->Write({1.0, 1.0}).code(), StatusCode::kFailedPrecondition);
  // ClearFaults recovers.
  const Status c = drive_->ClearFaults();
  ASSERT_TRUE(c.ok()) << c.ToString();
  EXPECT_TRUE(drive_->latched_fault().ok());
  ASSERT_TRUE(drive_->Write({1.0, 1.0}).ok());
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 10);
}

TEST_P(DriveTest, FailedReadAlsoStopsBothWheels) {
  StartServer();
  Up(Options());
  Cycle({5.0, 5.0}, 50 * kMs);
  server_->SetAnswering(1, false);
  hal::DriveFeedback fb;
  const Status r = drive_->Read(&fb);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r, "0x20A5")) << r.ToString();
  EXPECT_FALSE(drive_->latched_fault().ok());
  server_->SetAnswering(1, true);
  EXPECT_EQ(drive_->Write({5.0, 5.0}).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 0);  // the refused Write delivered the stop
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), 0);
}

TEST_P(DriveTest, RaisedFaultBitLatchesAndClearFaultsRecovers) {
  StartServer();
  Up(Options());
  Cycle({3.0, 3.0}, 50 * kMs);
  model_->RaiseFault(Wheel::kRight, zlac::kFaultOverCurrent);
  hal::DriveFeedback fb;
  const Status r = drive_->Read(&fb);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r, "drive alarm")) << r.ToString();
  EXPECT_TRUE(Contains(r, "right 0x0004 (over-current)")) << r.ToString();
  EXPECT_EQ(fb.right_faults, zlac::kFaultOverCurrent);  // feedback still delivered
  EXPECT_FALSE(fb.enabled);
  EXPECT_FALSE(drive_->latched_fault().ok());
  EXPECT_EQ(drive_->Write({3.0, 3.0}).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 0);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), 0);
  // Later reads deliver feedback without reporting the same alarm again.
  EXPECT_TRUE(drive_->Read(&fb).ok());
  const Status c = drive_->ClearFaults();
  ASSERT_TRUE(c.ok()) << c.ToString();
  EXPECT_EQ(Reg(zlac::kFaultRight), 0);
  fb = Cycle({3.0, 3.0}, 50 * kMs);
  fb = Cycle({3.0, 3.0}, 200 * kMs);  // inside the 500 ms watchdog
  EXPECT_TRUE(fb.enabled);
  EXPECT_TRUE(model_->output(Wheel::kLeft).enabled);
  EXPECT_NEAR(fb.speed.right, RpmToRadPerSec(29), 1e-9);
}

TEST_P(DriveTest, EmergencyStopLatchesUntilClearFaults) {
  StartServer();
  Up(Options());
  Cycle({3.0, 3.0}, 50 * kMs);
  ASSERT_TRUE(drive_->EmergencyStop().ok());
  EXPECT_EQ(Reg(zlac::kControlWord), zlac::kCmdEmergencyStop);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 0);
  EXPECT_EQ(drive_->latched_fault().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(drive_->Write({1.0, 1.0}).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(drive_->ClearFaults().ok());
  EXPECT_EQ(Reg(zlac::kControlWord), zlac::kCmdEnable);
  EXPECT_TRUE(drive_->Write({1.0, 1.0}).ok());
}

TEST_P(DriveTest, DeactivateStopsWaitsForTheRampAndDisables) {
  StartServer();
  Zlac8015dOptions o = Options();
  o.drive.decel_ms = 1000;  // 120 rpm take 120 ms to stop
  o.drive.max_wheel_rad_s = 20;
  Up(o);
  hal::DriveFeedback fb;
  for (int i = 0; i < 10; ++i) fb = Cycle({RpmToRadPerSec(120), RpmToRadPerSec(120)}, 100 * kMs);
  ASSERT_NEAR(model_->output(Wheel::kLeft).speed_rpm, 120, 1e-9);
  const std::int64_t t0 = clock_.NowNs();
  {
    Stepper stepper(clock_);
    const Status s = drive_->Deactivate();
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  EXPECT_GE(clock_.NowNs() - t0, 120 * kMs);  // it waited for the ramp, in model time
  EXPECT_LT(clock_.NowNs() - t0, 1000 * kMs);
  EXPECT_EQ(Reg(zlac::kControlWord), zlac::kCmdDisable);
  EXPECT_FALSE(model_->output(Wheel::kLeft).enabled);
  EXPECT_NEAR(model_->output(Wheel::kLeft).speed_rpm, 0, 0.5);
  EXPECT_NEAR(model_->output(Wheel::kRight).speed_rpm, 0, 0.5);
  EXPECT_EQ(drive_->Write({1.0, 1.0}).code(), StatusCode::kFailedPrecondition);  // inactive
  // Activate again brings it back up.
  ASSERT_TRUE(drive_->Activate().ok());
  EXPECT_EQ(Reg(zlac::kControlWord), zlac::kCmdEnable);
}

TEST_P(DriveTest, DrivesWatchdogStopsTheWheelsWhenTheClientGoesSilent) {
  StartServer();
  Zlac8015dOptions o = Options();
  o.drive.watchdog_ms = 300;
  o.drive.decel_ms = 100;  // 60 rpm in 6 ms
  Up(o);
  for (int i = 0; i < 5; ++i) Cycle({RpmToRadPerSec(60), RpmToRadPerSec(60)}, 50 * kMs);
  const std::int64_t last_request = clock_.NowNs();
  ASSERT_NEAR(model_->output(Wheel::kLeft).speed_rpm, 60, 1e-9);
  // The daemon stops talking (it died); only model time passes.
  clock_.AdvanceTo(last_request + 299 * kMs);
  model_->Advance(clock_.NowNs());
  EXPECT_FALSE(model_->watchdog_tripped());
  EXPECT_NEAR(model_->output(Wheel::kLeft).speed_rpm, 60, 1e-9);
  clock_.AdvanceTo(last_request + 301 * kMs);
  model_->Advance(clock_.NowNs());
  EXPECT_TRUE(model_->watchdog_tripped());
  clock_.AdvanceTo(last_request + 320 * kMs);
  model_->Advance(clock_.NowNs());
  EXPECT_NEAR(model_->output(Wheel::kLeft).speed_rpm, 0, 1e-9);
  EXPECT_NEAR(model_->output(Wheel::kRight).speed_rpm, 0, 1e-9);
}

TEST_P(DriveTest, ConfigureNamesAnAbsentDrive) {
  StartServer();
  server_->SetAnswering(1, false);
  drive_ = std::make_unique<Zlac8015dDrive>(Options(), clock_);
  const Status s = drive_->Configure();
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s, "no ZLAC8015D-class drive answering")) << s.ToString();
  EXPECT_TRUE(Contains(s, "0x200D")) << s.ToString();
  EXPECT_TRUE(Contains(s, drive_->name())) << s.ToString();
  EXPECT_EQ(drive_->state(), hal::DeviceState::kError);
  // The bus has a drive at id 1 only: id 2 does not answer either.
  server_->SetAnswering(1, true);
  Zlac8015dOptions o = Options();
  o.slave_id = 2;
  Zlac8015dDrive other(o, clock_);
  const Status s2 = other.Configure();
  ASSERT_FALSE(s2.ok());
  EXPECT_TRUE(Contains(s2, "slave id 2")) << s2.ToString();
}

TEST_P(DriveTest, SlowAnswersPastTheResponseTimeoutLatchAndRecover) {
  StartServer();
  Up(Options());  // response timeout 100 ms
  Cycle({2.0, 2.0}, 20 * kMs);
  server_->SetExtraLatencyMs(250);
  const Status w = drive_->Write({2.0, 2.0});
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.code(), StatusCode::kTimeout) << w.ToString();
  server_->SetExtraLatencyMs(0);
  // Once the late answers have arrived, ClearFaults drops them before its own requests (they
  // would otherwise pair with its first request).
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const Status c = drive_->ClearFaults();
  ASSERT_TRUE(c.ok()) << c.ToString();
  for (int i = 0; i < 5; ++i) Cycle({2.0, 2.0}, 20 * kMs);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 19);
  EXPECT_GT(drive_->counters().failures, 0u);
}

TEST_P(DriveTest, StatusPollLatchesADriveDisabledBehindTheCartsBack) {
  StartServer();
  Zlac8015dOptions o = Options();
  o.status_read_period = 3;
  Up(o);
  Cycle({2.0, 2.0}, 20 * kMs);
  ASSERT_EQ(model_->WriteSingle(clock_.NowNs(), zlac::kControlWord, zlac::kCmdDisable),
            sim::ModbusException::kNone);
  Status s;
  hal::DriveFeedback fb;
  for (int i = 0; i < 3 && s.ok(); ++i) {
    clock_.AdvanceBy(20 * kMs);
    s = drive_->Read(&fb);
  }
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s, "control word (0x200E) reads 0x0007")) << s.ToString();
  EXPECT_EQ(drive_->Write({2.0, 2.0}).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 0);
}

INSTANTIATE_TEST_SUITE_P(Transports, DriveTest, ::testing::Values("tcp", "rtu"));

class DriveRtuTest : public DriveTest {};

TEST_P(DriveRtuTest, Rs485ModeOnAPtyIsAWarning) {
  StartServer();
  Zlac8015dOptions o = Options();
  o.rs485 = true;
  Up(o);
  ASSERT_EQ(drive_->warnings().size(), 1u);
  EXPECT_NE(drive_->warnings()[0].find("ENOTTY"), std::string::npos) << drive_->warnings()[0];
  EXPECT_TRUE(drive_->Write({1.0, 1.0}).ok());
}

TEST_P(DriveRtuTest, CrcErrorsAtARateLatchEveryTimeAndClearFaultsRecovers) {
  StartServer();
  Up(Options());
  server_->SetCrcErrorRate(0.15, 7);
  int failures = 0, cycles = 0;
  for (int i = 0; i < 60; ++i) {
    clock_.AdvanceBy(20 * kMs);
    if (!drive_->latched_fault().ok()) {
      (void)drive_->ClearFaults();  // may itself hit a damaged frame; it then stays latched
      continue;
    }
    ++cycles;
    hal::DriveFeedback fb;
    Status s = drive_->Write({2.0, 2.0});
    if (s.ok()) s = drive_->Read(&fb);
    if (s.ok()) continue;
    ++failures;
    EXPECT_TRUE(s.code() == StatusCode::kTimeout || s.code() == StatusCode::kCorrupt)
        << s.ToString();
    EXPECT_TRUE(Contains(s, "slave id 1") && Contains(s, "0x20")) << s.ToString();
    EXPECT_FALSE(drive_->latched_fault().ok());
    EXPECT_EQ(drive_->Write({2.0, 2.0}).code(), StatusCode::kFailedPrecondition);
  }
  EXPECT_GT(failures, 0);
  EXPECT_GT(cycles, failures);
  EXPECT_GT(server_->counters().corrupted_frames, 0u);
  // A clean line again: clear, and every cycle works.
  server_->SetCrcErrorRate(0.0, 1);
  Status c;
  for (int i = 0; i < 3 && !(c = drive_->ClearFaults()).ok(); ++i) {
  }
  ASSERT_TRUE(c.ok()) << c.ToString();
  for (int i = 0; i < 10; ++i) Cycle({2.0, 2.0}, 20 * kMs);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 19);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedRight), -19);
}

// Replies with a good CRC that answer another question (another slave, another function, fewer
// registers, another address echoed): the backend must take none of them, and latch.
TEST_P(DriveRtuTest, WrongRepliesWithAGoodCrcAreNeverTaken) {
  StartServer();
  Up(Options());
  server_->SetWrongReplyRate(1.0, 11);
  for (int i = 0; i < 15; ++i) {
    clock_.AdvanceBy(20 * kMs);
    if (!drive_->latched_fault().ok()) {
      const Status c = drive_->ClearFaults();
      EXPECT_FALSE(c.ok()) << "ClearFaults took a wrong reply";
      continue;
    }
    hal::DriveFeedback fb;
    const Status w = drive_->Write({2.0, 2.0});
    EXPECT_FALSE(w.ok()) << "a write took a wrong reply";
    // libmodbus names a reply it can check (slave, function) and waits past one whose length
    // does not fit the question: corrupt or timed out, never taken.
    EXPECT_TRUE(w.code() == StatusCode::kCorrupt || w.code() == StatusCode::kTimeout)
        << w.ToString();
    EXPECT_FALSE(drive_->latched_fault().ok());
  }
  EXPECT_GT(server_->counters().wrong_replies, 15u);
  server_->SetWrongReplyRate(0.0, 1);
  ASSERT_TRUE(drive_->ClearFaults().ok());
  for (int i = 0; i < 5; ++i) Cycle({2.0, 2.0}, 20 * kMs);
  EXPECT_EQ(SignedReg(zlac::kTargetSpeedLeft), 19);
}

INSTANTIATE_TEST_SUITE_P(Pty, DriveRtuTest, ::testing::Values("rtu"));

}  // namespace
}  // namespace soi::cart::drive
