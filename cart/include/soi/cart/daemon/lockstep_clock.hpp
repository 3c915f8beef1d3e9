// LockstepClock: the daemon's clock when soi-sim runs in lockstep (`clock: lockstep`,
// docs/cartd.md "Lockstep"). The simulator's time moves only when the cart moves it, so a
// whole capture runs as fast as this machine allows instead of in real time.
//
// The conductor (the control loop's thread) moves time: its SleepUntil first waits until the
// capture pipeline has taken every frame the simulator announced so far (the drain), then asks
// the simulator to advance to the deadline (StepTo: the world runs there, renders the frames
// due on the way and sends every event before it answers), then moves this clock there and
// wakes the sleepers due. Any other thread's SleepUntil waits for the conductor to get there.
// Before a conductor starts (bring-up) and after it leaves (shutdown), a sleeping thread steps
// the simulator itself, one at a time.
//
// What lockstep leaves out: the cart's processing takes no simulator time (a frame is tracked
// before the world moves on, and the next control cycle sees it), so a lockstep run measures
// the system on a machine fast enough for real time; a real cart runs in real time, and the
// real-time simulator (clock: sim) is the test of whether it keeps up.
//
// When the simulator stops answering a step, the clock follows the steady clock from there (as
// `clock: sim` would), so the daemon's timeouts and the safety supervisor still run.
//
// Thread-safe: NowNs and SleepUntil from any thread; the rest from the conductor's thread or
// before it starts.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/proto/sim_link.hpp"

namespace soi::cart::daemon {

struct LockstepStats {
  std::uint64_t steps = 0;
  std::int64_t sim_ns = 0;           // simulator time advanced by steps
  std::int64_t wall_ns = 0;          // steady time since the clock was made
  std::int64_t step_wall_ns = 0;     // waiting for the simulator's replies
  std::int64_t drain_wall_ns = 0;    // waiting for the pipeline to take announced frames
  std::uint64_t drain_timeouts = 0;  // drains that gave up (see Drain)
  bool detached = false;             // the simulator stopped answering: steady time since

  // Simulator seconds per wall second since the clock was made.
  double speed() const;
};

class LockstepClock final : public Clock {
 public:
  // Connects to soi-sim's control socket; refused unless the simulator runs in lockstep.
  static Result<std::unique_ptr<LockstepClock>> Connect(const std::string& socket,
                                                        std::chrono::milliseconds reply_timeout);
  ~LockstepClock() override;
  LockstepClock(const LockstepClock&) = delete;
  LockstepClock& operator=(const LockstepClock&) = delete;

  std::int64_t NowNs() const override;
  bool SleepUntil(std::int64_t deadline_ns) override;

  // Waits (in real time) until the frames announced before `sequence_end` are through the
  // capture pipeline; returns false when it gave up (its own timeout). Runs on the conductor.
  using Drain = std::function<bool(std::uint64_t sequence_end)>;
  void SetDrain(Drain drain);
  // The calling thread conducts from now on; LeaveConductor hands stepping back to sleepers.
  void BecomeConductor();
  void LeaveConductor();

  LockstepStats stats() const;

 private:
  LockstepClock(std::unique_ptr<sim::SimLink> link, std::int64_t now_ns);
  // Drains, steps the simulator to `t_ns` and moves the clock; the caller holds step_mu_.
  void StepTo(std::int64_t t_ns);
  // The simulator is gone: time follows the steady clock from `steady_now`. Holds mu_.
  void DetachLocked(std::int64_t steady_now);
  LockstepStats Snapshot(std::int64_t steady_now) const;  // holds mu_

  std::unique_ptr<sim::SimLink> link_;  // used under step_mu_ only
  std::mutex step_mu_;                  // one step at a time
  Drain drain_;                         // conductor's (or under step_mu_ before it starts)
  std::uint64_t sequence_end_ = 0;      // the newest step's announced frames, under step_mu_

  mutable std::mutex mu_;  // time, conductor, stats
  std::condition_variable cv_;
  std::int64_t now_ns_;
  std::thread::id conductor_;
  bool has_conductor_ = false;
  std::int64_t detached_offset_ns_ = 0;  // steady minus simulator time once detached
  LockstepStats stats_;
  std::int64_t made_steady_ns_;
  std::int64_t last_report_steady_ns_ = 0, last_report_sim_ns_ = 0;  // the speed log's
};

}  // namespace soi::cart::daemon
