// soi-cartd as a process against soi-sim (real time) over Modbus RTU on a pty: a complete
// automated zigzag run of `office` checked against the simulator's truth, the reaction to every
// fault the simulator injects (docs/cartd.md has the table with these test names), and a SIGKILL
// mid-run after which the drive's watchdog stops the wheels and a restarted daemon resumes.
//
// The daemon's clock is the simulator's (clock: sim), so its stamps compare with the truth.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "cartd_harness.hpp"
#include "soi/cart/api/api_client.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/fiducial/survey.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::cart {
namespace {

namespace pb = ::soi::v1::cart;
namespace fs = std::filesystem;
using sim::hil::ChildProcess;
using sim::hil::SimProcess;
using sim::hil::TempPath;
using namespace std::chrono_literals;

constexpr double kDeg = 180.0 / std::numbers::pi;

class CartdHil : public ::testing::Test, protected hil::CartdHarness {
 protected:
  void SetUp() override { Open("cartd-hil"); }
  void TearDown() override { Close(HasFailure()); }
};

struct PoseErrors {
  double rms_position_m = 0;
  double rms_heading_deg = 0;
  std::size_t frames = 0;
};

// The recorded live pose of every frame against the simulator's truth at its stamp.
PoseErrors CompareWithTruth(const dataset::DatasetReader& reader, sim::SimClient& simc) {
  PoseErrors e;
  double sp = 0, sh = 0;
  for (std::size_t k = 0; k < reader.frame_count(); ++k) {
    const dataset::FrameRecord& r = reader.record(k);
    if (r.flags & dataset::kFlagPoseInvalid) continue;
    auto t = simc.TruthAt(r.capture_time_ns);
    if (!t.ok()) continue;
    const geom::Vec3d p(r.position[0], r.position[1], r.position[2]);
    const geom::SE3d::Quat q(r.orientation[0], r.orientation[1], r.orientation[2],
                             r.orientation[3]);
    const double dp = (p - t->camera.translation()).head<2>().norm();
    const double dh = std::abs(geom::SE2d::WrapAngle(
        std::atan2(q.toRotationMatrix()(1, 0), q.toRotationMatrix()(0, 0)) -
        std::atan2(t->camera.rotationMatrix()(1, 0), t->camera.rotationMatrix()(0, 0))));
    sp += dp * dp;
    sh += dh * dh;
    ++e.frames;
  }
  if (e.frames > 0) {
    e.rms_position_m = std::sqrt(sp / static_cast<double>(e.frames));
    e.rms_heading_deg = std::sqrt(sh / static_cast<double>(e.frames)) * kDeg;
  }
  return e;
}

// A whole zigzag run of the office, checked against the truth: every row covered, no frame
// lost, the live pose within its goals, tags in nine frames in ten. Returns the run's status.
pb::Status ZigzagRunOfOffice(hil::CartdHarness& h, sim::SimClient& simc, const char* what) {
  const auto t0 = std::chrono::steady_clock::now();
  h.StartRun("office");
  const pb::Status done = h.WaitFor(
      [](const pb::Status& s) {
        return s.run() == pb::RUN_STATE_DONE || s.run() == pb::RUN_STATE_STOPPED;
      },
      400s, "the run to end");
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(done.run(), pb::RUN_STATE_DONE) << done.run_end_reason();
  EXPECT_EQ(done.rows_done(), done.rows_total());
  EXPECT_GE(done.rows_total(), 4u);

  const fs::path run = h.Path("runs/office");
  EXPECT_TRUE(fs::exists(run / "plan.json"));
  EXPECT_TRUE(fs::exists(run / "progress.json"));
  EXPECT_TRUE(fs::exists(run / "coverage.png"));
  auto check = dataset::CheckDataset(run / "dataset");
  EXPECT_TRUE(check.ok()) << check.status().ToString();
  if (!check.ok()) return done;
  EXPECT_TRUE(check->issues.empty());
  EXPECT_FALSE(check->has_torn_tail());
  auto reader = dataset::DatasetReader::Open(run / "dataset");
  EXPECT_TRUE(reader.ok());
  if (!reader.ok()) return done;
  // Every frame the camera produced reached the dataset: the sequence has no gaps.
  const auto& first = (*reader)->record(0);
  const auto& last = (*reader)->record((*reader)->frame_count() - 1);
  EXPECT_EQ(last.frame_number - first.frame_number + 1, (*reader)->frame_count());
  EXPECT_GE((*reader)->frame_count(), 300u);
  const PoseErrors e = CompareWithTruth(**reader, simc);
  const double sim_s = static_cast<double>(last.capture_time_ns - first.capture_time_ns) * 1e-9;
  std::printf(
      "office run (%s): %zu frames, %u rows; live pose RMS %.2f mm, %.3f deg; %.1f s of "
      "simulator time in %.1f s (%.2f x real time)\n",
      what, (*reader)->frame_count(), done.rows_total(), e.rms_position_m * 1e3, e.rms_heading_deg,
      sim_s, wall_s, sim_s / wall_s);
  EXPECT_GE(e.frames, (*reader)->frame_count() * 9 / 10);
  EXPECT_LE(e.rms_position_m, 0.03);
  EXPECT_LE(e.rms_heading_deg, 0.5);
  // Detections went into the index.
  std::size_t with_tags = 0;
  for (std::size_t k = 0; k < (*reader)->frame_count(); ++k)
    with_tags += (*reader)->record(k).detections.size() >= 2;
  EXPECT_GE(with_tags, (*reader)->frame_count() * 9 / 10);
  return done;
}

TEST_F(CartdHil, ZigzagRunOfOfficeMatchesTruth) {
  ASSERT_NO_FATAL_FAILURE(Start());
  ZigzagRunOfOffice(*this, *simc_, "real time");
}

// The same run with the simulator in lockstep and the daemon moving its time (clock: lockstep):
// as fast as the machine allows, and not one frame dropped on the way (a frame the camera's
// ring or the pipeline dropped would leave a gap in the frame numbers).
TEST_F(CartdHil, ZigzagRunOfOfficeInLockstepMatchesTruth) {
  lockstep_ = true;
  ASSERT_NO_FATAL_FAILURE(Start());
  ZigzagRunOfOffice(*this, *simc_, "lockstep");
}

TEST_F(CartdHil, SigkillMidRunWatchdogStopsWheelsAndRestartResumes) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("killed");
  WaitFor(
      [](const pb::Status& s) {
        return s.rows_done() >= 1 && s.safety() == pb::SAFETY_STATE_MOVING;
      },
      200s, "one row covered");
  const pb::Status before = GetStatus();
  const std::uint64_t written = before.capture().written();
  api_.reset();
  kill(cartd_->pid(), SIGKILL);
  cartd_->Wait();
  // The drive's communication watchdog (300 ms) ramps both wheels to rest.
  const double stop_s = SecondsUntilWheelsStop(3.0);
  std::printf("SIGKILL: wheels at rest %.3f s (simulator time) after the kill\n", stop_s);
  EXPECT_GE(stop_s, 0.0) << "the wheels never stopped";
  EXPECT_LE(stop_s, 1.0);

  const fs::path ds = Path("runs/killed/dataset");
  {
    auto reader = dataset::DatasetReader::Open(ds);
    ASSERT_TRUE(reader.ok()) << reader.status().ToString();
    // Every frame committed before the kill (durability: every frame) is there.
    EXPECT_GE((*reader)->frame_count(), written);
  }
  ASSERT_NO_FATAL_FAILURE(StartCartd());
  StartRun("killed", /*resume=*/true);
  // The restarted daemon goes on from the rows the killed one covered, and covers more (a whole
  // run to its end is CartdHil.ZigzagRunOfOfficeMatchesTruth's), then stops cleanly.
  const pb::Status resumed = WaitFor(
      [](const pb::Status& s) { return s.run() == pb::RUN_STATE_RUNNING && s.rows_total() > 0; },
      60s, "the resumed run");
  EXPECT_GE(resumed.rows_done(), before.rows_done()) << "the run started over";
  const std::uint32_t goal = std::min(before.rows_done() + 1, resumed.rows_total());
  const pb::Status more = WaitFor(
      [goal](const pb::Status& s) {
        return s.rows_done() >= goal || s.run() != pb::RUN_STATE_RUNNING;
      },
      200s, "a row covered after the restart");
  EXPECT_GE(more.rows_done(), goal) << more.run_end_reason();
  pb::Request stop;
  stop.mutable_stop_run();
  Call(stop);
  const pb::Status done = WaitFor(
      [](const pb::Status& s) {
        return s.run() == pb::RUN_STATE_DONE || s.run() == pb::RUN_STATE_STOPPED;
      },
      60s, "the resumed run to stop");
  EXPECT_TRUE(done.run() == pb::RUN_STATE_DONE || done.run() == pb::RUN_STATE_STOPPED);
  auto check = dataset::CheckDataset(ds);
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->issues.empty());
  auto reader = dataset::DatasetReader::Open(ds);
  ASSERT_TRUE(reader.ok());
  EXPECT_GT((*reader)->frame_count(), written);
  for (std::size_t k = 1; k < (*reader)->frame_count(); ++k)
    ASSERT_GT((*reader)->record(k).frame_number, (*reader)->record(k - 1).frame_number) << k;
}

TEST_F(CartdHil, EstopStopsPausesTheRunAndNeedsRearm) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("estop");
  WaitMoving();
  const auto pressed = simc_->Now();  // the edge's stamp is at most an injection later
  ASSERT_TRUE(pressed.ok());
  Inject("failure estop press");
  const pb::Status s =
      WaitFor([](const pb::Status& x) { return x.safety() == pb::SAFETY_STATE_ESTOP_LATCHED; }, 5s,
              "the e-stop latch");
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
  const pb::Status after = WaitFor(
      [](const pb::Status& x) { return x.last_estop_latency_ms() != 0; }, 5s, "the e-stop latency");
  // The same latency seen from the drive: when the stop command arrived there.
  const auto truth = simc_->TruthNow();
  ASSERT_TRUE(truth.ok());
  ASSERT_GT(truth->drive_stop_command_ns, *pressed) << "the drive never received a stop";
  const double at_drive_ms = static_cast<double>(truth->drive_stop_command_ns - *pressed) * 1e-6;
  std::printf(
      "e-stop edge to zero-speed write: %.2f ms by the cart, %.2f ms at the drive "
      "(simulator time)\n",
      after.last_estop_latency_ms(), at_drive_ms);
  // The goal (50 ms) is asserted in deterministic time by CartdLockstep (the daemon's control
  // loop on a ManualClock); here the simulator runs in real time on a loaded machine, so this
  // checks the stop came well within a deadman period, and that the cart's own figure tells the
  // truth: it ends when the write's reply is back, so after the drive had it (less the clock
  // offset's error: half the quickest of 16 round trips at start, which a loaded machine has
  // stretched past 5 ms once), and not long after.
  EXPECT_LE(at_drive_ms, 500.0);
  EXPECT_GE(after.last_estop_latency_ms(), at_drive_ms - 20.0);
  EXPECT_LE(after.last_estop_latency_ms(), at_drive_ms + 100.0);
  EXPECT_EQ(
      WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_PAUSED; }, 5s, "the pause")
          .run(),
      pb::RUN_STATE_PAUSED);
  pb::Request rearm;
  rearm.mutable_rearm();
  EXPECT_FALSE(CallStatus(rearm).ok()) << "re-arm must be refused while the button is pressed";
  Inject("failure estop release");
  std::this_thread::sleep_for(300ms);
  EXPECT_TRUE(CallStatus(rearm).ok());
  EnableAndResume();
  (void)s;
}

// GPIO line loss (the expander unplugged): the e-stop can no longer be read, so the cart latches
// as for a press and pauses the run; once the lines are back the daemon reopens them by itself
// and the operator re-arms.
TEST_F(CartdHil, LostGpioLatchesAndPausesTheRunUntilTheLinesAreBack) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("gpio");
  WaitMoving();
  Inject("failure gpio lost");
  const pb::Status s = WaitFor(
      [](const pb::Status& x) {
        return x.safety() == pb::SAFETY_STATE_ESTOP_LATCHED && x.run() == pb::RUN_STATE_PAUSED;
      },
      5s, "the latch and the pause");
  EXPECT_NE(s.stop_reason().find("gpio"), std::string::npos) << s.stop_reason();
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
  pb::Request rearm;
  rearm.mutable_rearm();
  EXPECT_FALSE(CallStatus(rearm).ok()) << "re-arm must be refused while GPIO is lost";
  Inject("failure gpio ok");
  Status r;
  for (int i = 0; i < 30 && !(r = CallStatus(rearm)).ok(); ++i) std::this_thread::sleep_for(100ms);
  ASSERT_TRUE(r.ok()) << "no re-arm within 3 s of the lines' return: " << r.ToString();
  EnableAndResume();
}

// The operator's link goes silent (a console on a dropped Wi-Fi link) during a run that needs it:
// the wheels stop and the run pauses; once the operator is back, resume continues it.
TEST_F(CartdHil, LostOperatorLinkPausesTheRunAndResumeContinuesIt) {
  ASSERT_NO_FATAL_FAILURE(Start({}, "", /*console_link=*/true));
  StartRun("link");
  WaitMoving();
  const double stopped_s = SecondsUntilWheelsStop(4.0);  // no API call: the link is silent
  EXPECT_GE(stopped_s, 0.5) << "stopped before the link's 1 s timeout could have run out";
  EXPECT_LE(stopped_s, 2.0);
  // The status may trail the stop by the capture's flush: wait for the pause it reports.
  const pb::Status s =
      WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_PAUSED; }, 3s, "the pause");
  EXPECT_NE(s.stop_reason().find("unsupervised"), std::string::npos) << s.stop_reason();
  EnableAndResume();
}

TEST_F(CartdHil, BumperHitStopsAndPausesTheRun) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("bumper");
  WaitMoving();
  Inject("failure bumper front hit");
  const pb::Status s =
      WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_PAUSED; }, 5s, "the pause");
  EXPECT_NE(s.stop_reason().find("bumper"), std::string::npos) << s.stop_reason();
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
}

TEST_F(CartdHil, DriveNotAnsweringLatchesAFaultAndTheWatchdogStopsTheWheels) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("drive-off");
  WaitMoving();
  Inject("failure drive off");
  const double stop_s = SecondsUntilWheelsStop(3.0);
  EXPECT_GE(stop_s, 0.0);
  EXPECT_LE(stop_s, 1.0);
  const pb::Status s =
      WaitFor([](const pb::Status& x) { return x.safety() == pb::SAFETY_STATE_FAULT; }, 5s,
              "the drive fault");
  EXPECT_FALSE(s.drive_fault().empty());
  EXPECT_EQ(
      WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_PAUSED; }, 5s, "the pause")
          .run(),
      pb::RUN_STATE_PAUSED);
  Inject("failure drive on");
  std::this_thread::sleep_for(300ms);
  pb::Request rearm;
  rearm.mutable_rearm();
  EXPECT_TRUE(CallStatus(rearm).ok());
  pb::Request en;
  en.mutable_enable();
  EXPECT_TRUE(CallStatus(en).ok()) << "Enable clears the drive's latched fault";
  EXPECT_EQ(WaitFor([](const pb::Status& x) { return x.safety() == pb::SAFETY_STATE_ENABLED; }, 5s,
                    "enabled")
                .drive_fault(),
            "");
}

TEST_F(CartdHil, DriveFaultBitLatchesAFault) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("fault-bit");
  WaitMoving();
  Inject("failure drive fault left over_current");
  const pb::Status s =
      WaitFor([](const pb::Status& x) { return x.safety() == pb::SAFETY_STATE_FAULT; }, 5s,
              "the drive fault");
  EXPECT_EQ(s.drive_faults_left() & 0x4, 0x4u);
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
}

TEST_F(CartdHil, CrcErrorsLatchAFaultOnAFailedWrite) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("crc");
  WaitMoving();
  Inject("failure drive crc 0.5");
  WaitFor([](const pb::Status& x) { return x.safety() == pb::SAFETY_STATE_FAULT; }, 10s,
          "the drive fault");
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
}

TEST_F(CartdHil, LowBatteryEndsTheRun) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("battery");
  WaitMoving();
  Inject("failure battery low 0.3");
  const pb::Status s = WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_STOPPED; },
                               20s, "the run to end");
  EXPECT_NE(s.run_end_reason().find("battery"), std::string::npos) << s.run_end_reason();
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
}

TEST_F(CartdHil, DiskFullStopsTheRunWithAConsistentDataset) {
  ASSERT_NO_FATAL_FAILURE(Start({}, ", free_space: sim"));
  StartRun("disk");
  WaitFor([](const pb::Status& x) { return x.capture().written() >= 20; }, 40s, "frames written");
  Inject("failure disk full");
  const pb::Status s = WaitFor([](const pb::Status& x) { return x.run() == pb::RUN_STATE_STOPPED; },
                               20s, "the run to end");
  EXPECT_NE(s.run_end_reason().find("disk_reserve"), std::string::npos) << s.run_end_reason();
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
  auto check = dataset::CheckDataset(Path("runs/disk/dataset"));
  ASSERT_TRUE(check.ok()) << check.status().ToString();
  EXPECT_TRUE(check->issues.empty());
  EXPECT_FALSE(check->has_torn_tail());
  EXPECT_GE(check->frames_ok, 20u);
}

TEST_F(CartdHil, CameraStallFallsBackToOdometryAndRecovers) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("stall");
  WaitMoving();
  WaitFor([](const pb::Status& x) { return x.pose_source() == pb::POSE_SOURCE_FIDUCIALS; }, 10s,
          "a fix");
  const std::uint64_t before = GetStatus().capture().captured();
  Inject("failure camera stall 2");
  std::this_thread::sleep_for(1500ms);
  const pb::Status during = GetStatus();
  EXPECT_LE(during.capture().captured(), before + 2) << "frames kept coming during the stall";
  WaitFor([](const pb::Status& x) { return x.pose_source() == pb::POSE_SOURCE_FIDUCIALS; }, 10s,
          "fiducials again after the stall");
  EXPECT_GT(GetStatus().capture().captured(), during.capture().captured());
}

TEST_F(CartdHil, DroppedFramesAreCounted) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("drops");
  WaitMoving();
  Inject("failure camera drop 0.5");
  const pb::Status s = WaitFor(
      [](const pb::Status& x) {
        auto it = x.capture().dropped().find("camera_gap");
        return it != x.capture().dropped().end() && it->second >= 3;
      },
      20s, "camera gaps counted");
  EXPECT_GE(s.capture().dropped().at("camera_gap"), 3u);
}

// Garbled frames (half a frame, another geometry, a stamp 2 s back) are dropped as bad frames,
// named in the log, and the run goes on writing the good ones.
TEST_F(CartdHil, GarbledFramesAreDroppedAndTheRunGoesOn) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("garbage");
  WaitMoving();
  const std::uint64_t before = GetStatus().capture().written();
  Inject("failure camera garbage 0.3");
  const pb::Status s = WaitFor(
      [before](const pb::Status& x) {
        auto it = x.capture().dropped().find("bad_frame");
        return it != x.capture().dropped().end() && it->second >= 6 &&
               x.capture().written() >= before + 10;
      },
      20s, "bad frames dropped while good ones are written");
  EXPECT_EQ(s.run(), pb::RUN_STATE_RUNNING);
  Inject("failure camera ok");
}

TEST_F(CartdHil, WheelSlipIsCorrectedByFiducials) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("slip");
  WaitMoving();
  Inject("failure wheels slip 0.4 1.5");
  std::this_thread::sleep_for(2500ms);
  // After the burst the live pose agrees with the truth again.
  WaitFor([](const pb::Status& x) { return x.pose_source() == pb::POSE_SOURCE_FIDUCIALS; }, 10s,
          "a fix");
  std::this_thread::sleep_for(500ms);
  const pb::Status s = GetStatus();
  // The cart's clock is the simulator's time measured once through an offset; on a loaded
  // machine the simulator's physics can trail it by a tick, so its truth for that instant may
  // not exist yet: wait for the simulator to reach it.
  auto t = simc_->TruthAt(s.time_ns());
  for (int k = 0; k < 200 && !t.ok(); ++k) {
    std::this_thread::sleep_for(5ms);
    t = simc_->TruthAt(s.time_ns());
  }
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  const double err = std::hypot(s.pose().x() - t->cart.x, s.pose().y() - t->cart.y);
  std::printf("after a slip burst: live pose %.1f mm from the truth\n", err * 1e3);
  EXPECT_LE(err, 0.03);
}

TEST_F(CartdHil, DeadmanExpiryStopsTeleopAfterHalfASecond) {
  ASSERT_NO_FATAL_FAILURE(Start());
  AcquireAndEnable();
  std::int64_t last_sent_ns = 0;
  for (std::uint64_t seq = 1; seq <= 20; ++seq) {
    pb::Request d;
    d.mutable_drive()->set_sequence(seq);
    d.mutable_drive()->set_linear_m_s(0.1);
    d.mutable_drive()->set_deadman(true);
    const auto sent = simc_->Now();
    ASSERT_TRUE(sent.ok());
    last_sent_ns = *sent;
    Call(d);
    std::this_thread::sleep_for(50ms);
  }
  // No more commands: the deadman expires.
  const pb::Status s = WaitFor([](const pb::Status& x) { return x.last_deadman_stop_ms() > 0; }, 5s,
                               "the deadman stop");
  EXPECT_GE(SecondsUntilWheelsStop(2.0), 0.0);
  const auto truth = simc_->TruthNow();
  ASSERT_TRUE(truth.ok());
  ASSERT_GT(truth->drive_stop_command_ns, last_sent_ns) << "the drive never received a stop";
  // From before the last command was sent: an upper bound of the time since it arrived.
  const double at_drive_ms =
      static_cast<double>(truth->drive_stop_command_ns - last_sent_ns) * 1e-6;
  std::printf(
      "deadman: last command to zero-speed write %.1f ms by the cart, at most %.1f ms at "
      "the drive (simulator time)\n",
      s.last_deadman_stop_ms(), at_drive_ms);
  // Never before the timeout; how soon after it (goal: 50 ms) is reported.
  EXPECT_GE(s.last_deadman_stop_ms(), 500.0);
  EXPECT_LE(s.last_deadman_stop_ms(), 1000.0);
  EXPECT_LE(at_drive_ms, 1000.0);
}

TEST_F(CartdHil, PowerLossKeepsEveryCommittedFrame) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("power");
  WaitFor([](const pb::Status& x) { return x.capture().written() >= 30; }, 40s, "frames written");
  const std::uint64_t written = GetStatus().capture().written();
  api_.reset();
  (void)simc_->InjectFault("failure power loss");  // the reply may never come
  cartd_->Wait();
  sim_->Wait();
  auto check = dataset::CheckDataset(Path("runs/power/dataset"));
  ASSERT_TRUE(check.ok()) << check.status().ToString();
  EXPECT_GE(check->frames_ok, written);
  // A torn tail is allowed (the power went mid-write); repair trims it and keeps the rest.
  auto repair = dataset::RepairDataset(Path("runs/power/dataset"));
  ASSERT_TRUE(repair.ok());
  auto reader = dataset::DatasetReader::Open(Path("runs/power/dataset"));
  ASSERT_TRUE(reader.ok());
  EXPECT_GE((*reader)->frame_count(), written);
}

TEST_F(CartdHil, ApiRefusesDrivingWithoutAuthorityAndMalformedRequests) {
  ASSERT_NO_FATAL_FAILURE(Start());
  pb::Request d;
  d.mutable_drive()->set_sequence(1);
  d.mutable_drive()->set_deadman(true);
  auto r = api_->CallRaw(d);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->error().code(), pb::ERROR_CODE_FAILED_PRECONDITION);
  auto bad = api_->SendBytes(std::string("\xff\xff\xff\x01garbage", 11));
  ASSERT_TRUE(bad.ok());
  EXPECT_EQ(bad->error().code(), pb::ERROR_CODE_MALFORMED);
  // A second client cannot take control from the first, but may press the e-stop.
  AcquireAndEnable();
  auto other = api::ApiClient::Connect(Path("cartd.sock"), "other");
  ASSERT_TRUE(other.ok());
  pb::Request a;
  a.mutable_acquire_control();
  auto denied = (*other)->CallRaw(a);
  ASSERT_TRUE(denied.ok());
  EXPECT_EQ(denied->error().code(), pb::ERROR_CODE_PERMISSION_DENIED);
  // Nor drive while the first holds it: that refusal says who holds it.
  auto drive = (*other)->CallRaw(d);
  ASSERT_TRUE(drive.ok());
  EXPECT_EQ(drive->error().code(), pb::ERROR_CODE_PERMISSION_DENIED);
  EXPECT_NE(drive->error().message().find("held by"), std::string::npos);
  pb::Request e;
  e.mutable_estop()->set_reason("from a watcher");
  EXPECT_TRUE((*other)->Call(e).ok());
  WaitFor([](const pb::Status& x) { return x.safety() == pb::SAFETY_STATE_ESTOP_LATCHED; }, 5s,
          "the latch");
}

TEST_F(CartdHil, SigtermStopsCleanly) {
  ASSERT_NO_FATAL_FAILURE(Start());
  StartRun("term");
  WaitFor([](const pb::Status& x) { return x.capture().written() >= 20; }, 40s, "frames written");
  api_.reset();
  const int status = cartd_->Signal(SIGTERM);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_GE(SecondsUntilWheelsStop(1.0), 0.0);
  auto check = dataset::CheckDataset(Path("runs/term/dataset"));
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->issues.empty());
  EXPECT_FALSE(check->has_torn_tail());
}

// GetMap: the console's map is the scene file's floor plan and the surveyed fiducial map the
// config names (not the scene's exact tags).
TEST_F(CartdHil, GetMapAnswersTheOfficeFloorPlanAndFiducials) {
  ASSERT_NO_FATAL_FAILURE(Start());
  auto scene = scene::LoadScene(SOI_SCENES_DIR "/office.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto survey = fiducial::LoadFiducialSurvey(SOI_SCENES_DIR "/office-survey.yaml");
  ASSERT_TRUE(survey.ok()) << survey.status().ToString();
  pb::Request req;
  req.mutable_get_map();
  const pb::Reply reply = Call(req);
  ASSERT_EQ(reply.error().code(), pb::ERROR_CODE_NONE) << reply.error().message();
  ASSERT_TRUE(reply.has_map());
  const pb::MapView& m = reply.map();
  EXPECT_EQ(m.scene_name(), scene->name);
  ASSERT_EQ(m.fiducials_size(), static_cast<int>(survey->fiducials.size()));
  ASSERT_GT(m.fiducials_size(), 0);
  // office-survey.yaml's tag 2 (misread by 15 cm: office.yaml has it at [4, 1.5, 0.8]).
  const pb::MapView::Fiducial* two = nullptr;
  for (const pb::MapView::Fiducial& f : m.fiducials())
    if (f.id() == 2) two = &f;
  ASSERT_NE(two, nullptr);
  const int k = survey->Find(scene::TagFamily::kTag36h11, 2);
  ASSERT_GE(k, 0);
  const scene::Fiducial& surveyed = survey->fiducials[static_cast<std::size_t>(k)].tag;
  EXPECT_NEAR(two->x(), surveyed.pose.translation().x(), 1e-9);
  EXPECT_NEAR(two->y(), surveyed.pose.translation().y(), 1e-9);
  EXPECT_NEAR(two->z(), surveyed.pose.translation().z(), 1e-9);
  EXPECT_GT(std::hypot(two->x() - 4.0, two->y() - 1.5, two->z() - 0.8), 0.1);
  EXPECT_NEAR(std::abs(two->yaw()), std::numbers::pi, 0.05);
  EXPECT_NEAR(two->size_m(), 0.2, 1e-12);
  const scene::FloorPlan plan(*scene);
  EXPECT_EQ(m.walls_size(), static_cast<int>(plan.walls().size()));
  ASSERT_GT(m.walls_size(), 0);
  EXPECT_NEAR(m.walls(0).x0(), plan.walls()[0].a.x(), 1e-12);
  EXPECT_NEAR(m.walls(0).y1(), plan.walls()[0].b.y(), 1e-12);
  EXPECT_GE(m.walkable().xy_size(), 6);  // a polygon: at least three vertices
  EXPECT_EQ(m.walkable().xy_size() % 2, 0);
}

// The camera streams while no run records: the live pose comes from fiducials before any run.
TEST_F(CartdHil, LiveCameraGivesAFiducialPoseWithoutARun) {
  ASSERT_NO_FATAL_FAILURE(Start());
  const pb::Status s = WaitFor(
      [](const pb::Status& x) {
        return x.pose_source() == pb::POSE_SOURCE_FIDUCIALS && x.visible_fiducials_size() >= 2;
      },
      30s, "a fiducial fix without a run");
  EXPECT_EQ(s.run(), pb::RUN_STATE_IDLE);
  auto truth = simc_->TruthNow();
  ASSERT_TRUE(truth.ok());
  EXPECT_NEAR(s.pose().x(), truth->camera.translation().x(), 0.1);
  EXPECT_NEAR(s.pose().y(), truth->camera.translation().y(), 0.1);
  EXPECT_FALSE(fs::exists(Path("runs")) && !fs::is_empty(Path("runs")))
      << "the live camera wrote a dataset";
}

}  // namespace
}  // namespace soi::cart
