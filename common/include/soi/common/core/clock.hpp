// Injectable clock (docs/architecture.md, "Errors and validation"): everything that waits or stamps
// time takes a Clock&, so tests can run the simulator and the daemon in lockstep on a ManualClock.
//
// Time is a signed count of nanoseconds on a monotonic time line whose origin is the clock's
// own (not the Unix epoch).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <set>

namespace soi {

inline constexpr std::int64_t kNanosPerMicro = 1000;
inline constexpr std::int64_t kNanosPerMilli = 1'000'000;
inline constexpr std::int64_t kNanosPerSecond = 1'000'000'000;

// Interface. Implementations are thread-safe: NowNs and SleepUntil may be called from any
// number of threads at once.
class Clock {
 public:
  virtual ~Clock() = default;

  // Current time in nanoseconds; never decreases.
  virtual std::int64_t NowNs() const = 0;

  // Blocks the calling thread until NowNs() >= deadline_ns. Returns true when the deadline was
  // reached, false when the wait was cut short (ManualClock::Shutdown).
  virtual bool SleepUntil(std::int64_t deadline_ns) = 0;

  bool SleepFor(std::int64_t duration_ns) { return SleepUntil(NowNs() + duration_ns); }
  double NowSeconds() const { return static_cast<double>(NowNs()) * 1e-9; }
};

// std::chrono::steady_clock. Thread-safe; stateless, so one shared instance serves everyone.
class SteadyClock final : public Clock {
 public:
  std::int64_t NowNs() const override;
  bool SleepUntil(std::int64_t deadline_ns) override;

  static SteadyClock& Instance();
};

// A clock whose time moves only when AdvanceTo/AdvanceBy is called (by a test or by the
// simulator's lockstep loop). Sleepers wake as soon as time reaches their deadline.
// Thread-safe: any thread may read, sleep or advance.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::int64_t start_ns = 0) : now_ns_(start_ns) {}
  ~ManualClock() override { Shutdown(); }
  ManualClock(const ManualClock&) = delete;
  ManualClock& operator=(const ManualClock&) = delete;

  std::int64_t NowNs() const override;
  bool SleepUntil(std::int64_t deadline_ns) override;

  // Moves time forward to t (no-op when t is not later than now) and wakes due sleepers.
  void AdvanceTo(std::int64_t t_ns);
  void AdvanceBy(std::int64_t dt_ns);

  // Moves time to the earliest pending sleeper's deadline, if any; returns that deadline.
  // A lockstep loop uses it to jump straight to the next event.
  std::optional<std::int64_t> AdvanceToNextDeadline();

  // Number of threads blocked in SleepUntil right now, and the earliest deadline among them.
  std::size_t sleepers() const;
  std::optional<std::int64_t> NextDeadline() const;

  // Blocks (in real time, up to `timeout`) until at least `n` threads sleep on this clock.
  // Lets a test know a worker has reached its wait before it advances time. Returns whether
  // the count was reached.
  bool WaitForSleepers(std::size_t n, std::chrono::milliseconds timeout) const;

  // Wakes every sleeper with `false`; later SleepUntil calls return false at once unless the
  // deadline has already passed.
  void Shutdown();

 private:
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::int64_t now_ns_;
  std::multiset<std::int64_t> deadlines_;
  bool shut_down_ = false;
};

}  // namespace soi
