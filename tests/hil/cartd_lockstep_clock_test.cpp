// The daemon's LockstepClock against soi-sim --lockstep as a child process: the conductor's
// sleep moves the simulator, other threads wait for it, the drain is asked for every frame
// announced before a step (and those frames are already on the camera's connection when it is
// asked), a real-time simulator is refused, and a simulator that goes away leaves a clock that
// follows the steady clock.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "sim_process.hpp"
#include "soi/cart/daemon/api_fanout.hpp"
#include "soi/cart/daemon/lockstep_clock.hpp"
#include "soi/common/core/log.hpp"
#include "soi/proto/sim_link.hpp"

namespace soi::cart::daemon {
namespace {

namespace pb = ::soi::v1::sim;
using sim::hil::SimProcess;
using sim::hil::TempPath;
using namespace std::chrono_literals;
constexpr std::int64_t kMs = kNanosPerMilli;

class LockstepClockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(sim.WaitReady());
    auto c = LockstepClock::Connect(sock, 10s);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    clock = std::move(*c);
    auto l = sim::SimLink::Connect(sock, "lockstep-clock-test");
    ASSERT_TRUE(l.ok()) << l.status().ToString();
    probe = std::move(*l);
  }

  std::int64_t SimNow() {
    auto t = probe->Now();
    EXPECT_TRUE(t.ok()) << t.status().ToString();
    return t.ok() ? *t : -1;
  }

  const std::string sock = TempPath("soi-sim-lockstep");
  SimProcess sim{{"--scene", "office", "--lockstep", "--control", sock, "--camera-size", "64x64",
                  "--camera-rate", "10", "--log-level", "warn"}};
  std::unique_ptr<LockstepClock> clock;
  std::unique_ptr<sim::SimLink> probe;
};

TEST_F(LockstepClockTest, TheConductorsSleepMovesTheSimulatorAndOthersWaitForIt) {
  const std::int64_t t0 = clock->NowNs();
  EXPECT_EQ(t0, SimNow());
  clock->BecomeConductor();
  std::atomic<std::int64_t> woke_at{-1};
  std::thread other([&] {
    ASSERT_TRUE(clock->SleepUntil(t0 + 55 * kMs));
    woke_at = clock->NowNs();
  });
  // The other thread cannot move time: only the conductor's sleeps do, 10 ms at a time.
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(woke_at.load(), -1);
  EXPECT_EQ(SimNow(), t0);
  for (int k = 1; k <= 10; ++k) {
    ASSERT_TRUE(clock->SleepUntil(t0 + k * 10 * kMs));
    EXPECT_EQ(clock->NowNs(), t0 + k * 10 * kMs);
    EXPECT_EQ(SimNow(), t0 + k * 10 * kMs);
  }
  other.join();
  // Woken by the first step past its deadline.
  EXPECT_EQ(woke_at.load(), t0 + 60 * kMs);
  const LockstepStats s = clock->stats();
  EXPECT_EQ(s.steps, 10u);
  EXPECT_EQ(s.sim_ns, 100 * kMs);
  EXPECT_FALSE(s.detached);

  // Without a conductor, a sleeping thread steps for itself.
  clock->LeaveConductor();
  std::thread alone([&] { EXPECT_TRUE(clock->SleepUntil(t0 + 150 * kMs)); });
  alone.join();
  EXPECT_EQ(SimNow(), t0 + 150 * kMs);
}

TEST_F(LockstepClockTest, TheDrainIsAskedForEveryFrameAnnouncedAndTheyAreAlreadyThere) {
  auto cam = sim::SimLink::Connect(sock, "lockstep-camera");
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  UniqueFd ring;
  ASSERT_TRUE((*cam)->OpenCamera(&ring).ok());
  ASSERT_TRUE((*cam)->StartCamera(pb::CAMERA_PIXEL_FORMAT_GRAY8).ok());

  // The drain runs on the conductor before each step: the frames announced so far must already
  // be readable on the camera's own connection, without waiting.
  std::uint64_t seen_end = 0;
  std::vector<std::uint64_t> asked;
  clock->SetDrain([&](std::uint64_t sequence_end) {
    asked.push_back(sequence_end);
    auto events = (*cam)->TakeEvents(0ms);
    EXPECT_TRUE(events.ok());
    if (!events.ok()) return false;
    for (const pb::Event& e : *events) {
      if (!e.has_frame_ready()) continue;
      seen_end = std::max(seen_end, e.frame_ready().sequence() + 1);
      EXPECT_TRUE((*cam)->ReleaseFrame(e.frame_ready().slot(), e.frame_ready().sequence()).ok());
    }
    EXPECT_EQ(seen_end, sequence_end) << "a frame announced before the step is not there yet";
    return true;
  });
  clock->BecomeConductor();
  const std::int64_t t0 = clock->NowNs();
  for (int k = 1; k <= 100; ++k) ASSERT_TRUE(clock->SleepUntil(t0 + k * 10 * kMs));
  // One second at 10 Hz: about ten frames, each seen by the drain of the step after it.
  ASSERT_EQ(asked.size(), 100u);
  EXPECT_GE(asked.back(), 9u);
  EXPECT_LE(asked.back(), 11u);
  EXPECT_EQ(clock->stats().drain_timeouts, 0u);
}

TEST_F(LockstepClockTest, ASimulatorThatGoesAwayLeavesTheSteadyClock) {
  // The daemon's log sink stamps each line with this clock: the clock's own error line must not
  // deadlock on it.
  std::atomic<int> lines{0};
  auto sink = std::make_shared<LogLineSink>([this] { return clock->NowNs(); },
                                            [&](const v1::cart::LogLine&) { ++lines; });
  AddLogSink(sink);
  clock->BecomeConductor();
  const std::int64_t t0 = clock->NowNs();
  ASSERT_TRUE(clock->SleepUntil(t0 + 10 * kMs));
  probe.reset();
  kill(sim.pid(), SIGKILL);
  sim.Wait();
  const auto w0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(clock->SleepUntil(t0 + 60 * kMs));
  const double waited_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count();
  EXPECT_TRUE(clock->stats().detached);
  // Detached at 10 ms of simulator time: the remaining 50 ms are slept in real time.
  EXPECT_GE(waited_ms, 45.0);
  EXPECT_GE(clock->NowNs(), t0 + 60 * kMs);
  const std::int64_t a = clock->NowNs();
  std::this_thread::sleep_for(20ms);
  EXPECT_GE(clock->NowNs() - a, 15 * kMs);
  RemoveLogSink(sink);
  EXPECT_GE(lines.load(), 1) << "the detach was not logged";
}

TEST(LockstepClockRealTime, ARealTimeSimulatorIsRefusedWithWhatToDo) {
  const std::string sock = TempPath("soi-sim-realtime");
  SimProcess sim{{"--scene", "office", "--control", sock, "--log-level", "warn"}};
  ASSERT_TRUE(sim.WaitReady());
  auto c = LockstepClock::Connect(sock, 2s);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("--lockstep"), std::string::npos) << c.status().ToString();
  EXPECT_NE(c.status().message().find(sock), std::string::npos) << c.status().ToString();
}

}  // namespace
}  // namespace soi::cart::daemon
