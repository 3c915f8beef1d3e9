#include "soi/common/core/clock.hpp"

#include <thread>

namespace soi {

std::int64_t SteadyClock::NowNs() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool SteadyClock::SleepUntil(std::int64_t deadline_ns) {
  const std::chrono::steady_clock::time_point deadline{std::chrono::nanoseconds(deadline_ns)};
  std::this_thread::sleep_until(deadline);
  return true;
}

SteadyClock& SteadyClock::Instance() {
  static SteadyClock clock;
  return clock;
}

std::int64_t ManualClock::NowNs() const {
  std::lock_guard lock(mu_);
  return now_ns_;
}

bool ManualClock::SleepUntil(std::int64_t deadline_ns) {
  std::unique_lock lock(mu_);
  if (now_ns_ >= deadline_ns) return true;
  if (shut_down_) return false;
  const auto it = deadlines_.insert(deadline_ns);
  // Advancers wait on the same condition variable for the sleeper count, so notify them.
  cv_.notify_all();
  cv_.wait(lock, [&] { return now_ns_ >= deadline_ns || shut_down_; });
  deadlines_.erase(it);
  cv_.notify_all();
  return now_ns_ >= deadline_ns;
}

void ManualClock::AdvanceTo(std::int64_t t_ns) {
  {
    std::lock_guard lock(mu_);
    if (t_ns <= now_ns_) return;
    now_ns_ = t_ns;
  }
  cv_.notify_all();
}

void ManualClock::AdvanceBy(std::int64_t dt_ns) {
  {
    std::lock_guard lock(mu_);
    if (dt_ns <= 0) return;
    now_ns_ += dt_ns;
  }
  cv_.notify_all();
}

std::optional<std::int64_t> ManualClock::AdvanceToNextDeadline() {
  std::int64_t next = 0;
  {
    std::lock_guard lock(mu_);
    if (deadlines_.empty()) return std::nullopt;
    next = *deadlines_.begin();
    if (next > now_ns_) now_ns_ = next;
  }
  cv_.notify_all();
  return next;
}

std::size_t ManualClock::sleepers() const {
  std::lock_guard lock(mu_);
  return deadlines_.size();
}

std::optional<std::int64_t> ManualClock::NextDeadline() const {
  std::lock_guard lock(mu_);
  if (deadlines_.empty()) return std::nullopt;
  return *deadlines_.begin();
}

bool ManualClock::WaitForSleepers(std::size_t n, std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [&] { return deadlines_.size() >= n; });
}

void ManualClock::Shutdown() {
  {
    std::lock_guard lock(mu_);
    shut_down_ = true;
  }
  cv_.notify_all();
}

}  // namespace soi
