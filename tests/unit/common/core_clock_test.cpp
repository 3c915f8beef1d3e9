#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "soi/common/core/clock.hpp"

namespace soi {
namespace {

using std::chrono::milliseconds;

TEST(SteadyClock, MonotonicAndSleepReachesDeadline) {
  SteadyClock& clock = SteadyClock::Instance();
  const std::int64_t a = clock.NowNs();
  EXPECT_TRUE(clock.SleepUntil(a + kNanosPerMilli));
  EXPECT_GE(clock.NowNs(), a + kNanosPerMilli);
}

TEST(ManualClock, TimeMovesOnlyWhenAdvanced) {
  ManualClock clock(5 * kNanosPerSecond);
  EXPECT_EQ(clock.NowNs(), 5 * kNanosPerSecond);
  clock.AdvanceBy(250);
  EXPECT_EQ(clock.NowNs(), 5 * kNanosPerSecond + 250);
  clock.AdvanceTo(kNanosPerSecond);  // backwards: ignored
  EXPECT_EQ(clock.NowNs(), 5 * kNanosPerSecond + 250);
  EXPECT_TRUE(clock.SleepUntil(100));  // past deadline: returns at once
  EXPECT_DOUBLE_EQ(clock.NowSeconds(), 5.00000025);
}

TEST(ManualClock, SleeperWakesOnlyWhenDeadlinePasses) {
  ManualClock clock;
  std::atomic<bool> woke{false};
  std::atomic<bool> result{false};
  std::thread sleeper([&] {
    result = clock.SleepUntil(1000);
    woke = true;
  });
  ASSERT_TRUE(clock.WaitForSleepers(1, milliseconds(10000)));
  EXPECT_EQ(clock.NextDeadline(), 1000);
  clock.AdvanceTo(999);
  // The sleeper is still registered: it cannot leave before its deadline.
  EXPECT_EQ(clock.sleepers(), 1u);
  EXPECT_FALSE(woke);
  clock.AdvanceTo(1000);
  sleeper.join();
  EXPECT_TRUE(woke);
  EXPECT_TRUE(result);
  EXPECT_EQ(clock.sleepers(), 0u);
}

TEST(ManualClock, LockstepWakesSleepersInDeadlineOrder) {
  ManualClock clock;
  std::vector<std::int64_t> order;
  std::mutex mu;
  std::vector<std::thread> threads;
  for (std::int64_t d : {300, 100, 200}) {
    threads.emplace_back([&, d] {
      clock.SleepUntil(d);
      std::lock_guard lock(mu);
      order.push_back(d);
    });
  }
  ASSERT_TRUE(clock.WaitForSleepers(3, milliseconds(10000)));
  for (std::size_t woken = 1; woken <= 3; ++woken) {
    const auto next = clock.AdvanceToNextDeadline();
    ASSERT_TRUE(next.has_value());
    // Wait until the woken thread has recorded itself before jumping to the next deadline.
    for (;;) {
      {
        std::lock_guard lock(mu);
        if (order.size() >= woken) break;
      }
      std::this_thread::yield();
    }
    EXPECT_EQ(clock.sleepers(), 3 - woken);
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(order, (std::vector<std::int64_t>{100, 200, 300}));
  EXPECT_EQ(clock.NowNs(), 300);
  EXPECT_FALSE(clock.AdvanceToNextDeadline().has_value());
}

TEST(ManualClock, ShutdownReleasesSleepers) {
  ManualClock clock;
  std::atomic<int> result{-1};
  std::thread sleeper([&] { result = clock.SleepUntil(kNanosPerSecond) ? 1 : 0; });
  ASSERT_TRUE(clock.WaitForSleepers(1, milliseconds(10000)));
  clock.Shutdown();
  sleeper.join();
  EXPECT_EQ(result, 0);
  EXPECT_FALSE(clock.SleepFor(10));
  EXPECT_EQ(clock.NowNs(), 0);
}

}  // namespace
}  // namespace soi
