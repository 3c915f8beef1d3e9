#include "soi/cart/daemon/lockstep_clock.hpp"

#include <algorithm>
#include <utility>

#include "soi/common/core/log.hpp"

namespace soi::cart::daemon {

namespace {

// How often the conductor logs the speed it keeps (steady time).
constexpr std::int64_t kReportEveryNs = 30 * kNanosPerSecond;

std::int64_t SteadyNs() {
  return SteadyClock::Instance().NowNs();
}

}  // namespace

double LockstepStats::speed() const {
  return wall_ns > 0 ? static_cast<double>(sim_ns) / static_cast<double>(wall_ns) : 0.0;
}

Result<std::unique_ptr<LockstepClock>> LockstepClock::Connect(
    const std::string& socket, std::chrono::milliseconds reply_timeout) {
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<sim::SimLink> link,
                       sim::SimLink::Connect(socket, "soi-cartd-lockstep", reply_timeout));
  if (!link->hello().lockstep) {
    return FailedPrecondition("clock: lockstep: soi-sim at " + socket +
                              " runs in real time; start it with --lockstep, or use clock: sim");
  }
  SOI_ASSIGN_OR_RETURN(const std::int64_t now, link->Now());
  return std::unique_ptr<LockstepClock>(new LockstepClock(std::move(link), now));
}

LockstepClock::LockstepClock(std::unique_ptr<sim::SimLink> link, std::int64_t now_ns)
    : link_(std::move(link)),
      now_ns_(now_ns),
      made_steady_ns_(SteadyNs()),
      last_report_steady_ns_(made_steady_ns_) {}

LockstepClock::~LockstepClock() = default;

std::int64_t LockstepClock::NowNs() const {
  std::lock_guard lock(mu_);
  if (stats_.detached) return std::max(now_ns_, SteadyNs() - detached_offset_ns_);
  return now_ns_;
}

bool LockstepClock::SleepUntil(std::int64_t deadline_ns) {
  std::unique_lock lock(mu_);
  while (!stats_.detached && now_ns_ < deadline_ns) {
    if (has_conductor_ && conductor_ != std::this_thread::get_id()) {
      cv_.wait(lock, [&] { return now_ns_ >= deadline_ns || stats_.detached || !has_conductor_; });
      continue;
    }
    lock.unlock();
    {
      std::lock_guard step(step_mu_);
      if (NowNs() < deadline_ns) StepTo(deadline_ns);
    }
    lock.lock();
  }
  if (!stats_.detached) return true;
  const std::int64_t steady_deadline = deadline_ns + detached_offset_ns_;
  lock.unlock();
  return SteadyClock::Instance().SleepUntil(steady_deadline);
}

void LockstepClock::DetachLocked(std::int64_t steady_now) {
  detached_offset_ns_ = steady_now - now_ns_;
  stats_.detached = true;
  cv_.notify_all();
}

// Logs after mu_ is released: a log sink stamps its lines with this clock.
void LockstepClock::StepTo(std::int64_t t_ns) {
  const std::int64_t t0 = SteadyNs();
  bool drained = true;
  if (drain_) drained = drain_(sequence_end_);
  const std::int64_t t1 = SteadyNs();
  Result<v1::sim::Time> reached = link_->AdvanceTo(t_ns);
  const std::int64_t t2 = SteadyNs();
  auto log = GetLogger("cartd.lockstep");
  std::unique_lock lock(mu_);
  stats_.drain_wall_ns += t1 - t0;
  stats_.step_wall_ns += t2 - t1;
  if (!drained && stats_.drain_timeouts++ % 100 == 0) {
    const std::uint64_t times = stats_.drain_timeouts;
    lock.unlock();
    log->warn(
        "lockstep: the capture pipeline had not taken the frames before {} when its drain "
        "gave up; stepping on ({} times so far)",
        sequence_end_, times);
    lock.lock();
  }
  if (!reached.ok() || reached->now_ns() <= now_ns_) {
    const std::int64_t stayed = now_ns_;
    DetachLocked(t2);
    lock.unlock();
    if (!reached.ok()) {
      log->error("soi-sim did not step to {} ns: {}; the clock follows the steady clock from here",
                 t_ns, reached.status().ToString());
    } else {
      // It answered without moving (it cannot go further): as if it had gone.
      log->error(
          "soi-sim stayed at {} ns when asked for {} ns; the clock follows the steady "
          "clock from here",
          stayed, t_ns);
    }
    return;
  }
  const std::int64_t now = reached->now_ns();
  stats_.sim_ns += now - now_ns_;
  ++stats_.steps;
  now_ns_ = now;
  // As the simulator says: it counts from the camera's latest claim (a reopened camera).
  sequence_end_ = reached->frame_sequence_end();
  cv_.notify_all();
  if (t2 - last_report_steady_ns_ < kReportEveryNs) return;
  const LockstepStats s = Snapshot(t2);
  const double since = static_cast<double>(t2 - last_report_steady_ns_) * 1e-9;
  const double sim = static_cast<double>(s.sim_ns - last_report_sim_ns_) * 1e-9;
  last_report_steady_ns_ = t2;
  last_report_sim_ns_ = s.sim_ns;
  lock.unlock();
  log->info(
      "lockstep: {:.1f} s of simulator time in {:.1f} s ({:.2f} x real time); since the "
      "start {:.2f} x, {:.0f} % waiting for the pipeline, {:.0f} % for the simulator",
      sim, since, sim / since, s.speed(),
      100.0 * static_cast<double>(s.drain_wall_ns) / static_cast<double>(s.wall_ns),
      100.0 * static_cast<double>(s.step_wall_ns) / static_cast<double>(s.wall_ns));
}

void LockstepClock::SetDrain(Drain drain) {
  std::lock_guard step(step_mu_);
  drain_ = std::move(drain);
}

void LockstepClock::BecomeConductor() {
  std::lock_guard lock(mu_);
  conductor_ = std::this_thread::get_id();
  has_conductor_ = true;
}

void LockstepClock::LeaveConductor() {
  std::lock_guard lock(mu_);
  has_conductor_ = false;
  // Sleepers waiting for the conductor step for themselves from now on.
  cv_.notify_all();
}

LockstepStats LockstepClock::Snapshot(std::int64_t steady_now) const {
  LockstepStats s = stats_;
  s.wall_ns = steady_now - made_steady_ns_;
  return s;
}

LockstepStats LockstepClock::stats() const {
  std::lock_guard lock(mu_);
  return Snapshot(SteadyNs());
}

}  // namespace soi::cart::daemon
