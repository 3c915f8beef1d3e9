// SafetySupervisor: the cart's safety rules (docs/architecture.md, "Safety on the cart") as pure
// logic. The control loop feeds it every input it has (operator commands, GPIO edges, drive
// feedback and write results, battery, stop requests) and calls Cycle() once per control cycle;
// Cycle() says which wheel command may be written, whether the drive must be e-stopped or disabled,
// and whether an automated run must end. No I/O: time comes from the injected Clock, events go to
// an in-memory ring (and to an optional sink, e.g. the log), so every rule is testable in simulated
// time.
//
// State machine (docs/safety.md has the full table, one test per row):
//
//   kDisarmed --Enable(watchdog ok)--> kEnabled --fresh command / run command--> kMoving
//      ^                                  ^  |                                     |
//      |                                  |  +<-- deadman release, authority lost --+
//      |                                  +---- fresh command ---- kStopped(reason) <--+
//      |                                                           (deadman expiry, bumper,
//   Rearm (line released, fault cleared)                            stop request, run ended)
//      |
//   kEstopLatched <-- GPIO or console e-stop, from any state
//   kFault        <-- failed drive write, drive fault bits or latched fault, from any state
//
// Rules chosen where the design leaves a choice:
// - Deadman: under teleop, motion needs a fresh (strictly newer sequence) command with the
//   deadman held at most deadman_timeout (0.5 s) ago; at exactly 0.5 s after the last fresh
//   command the output is zero. A later fresh command resumes (kStopped is not latching).
// - Automated run: "supervised" means the run was started while enabled, the follower's command
//   stream is fresh (same 0.5 s timeout), and, by config, the console link is alive (a heartbeat
//   within console_link_timeout) and/or the operator's gamepad deadman is held. Losing any of
//   these stops the wheels and ends the run. Operator drive commands are refused during a run.
// - Bumper: while a bumper is pressed only commands that back away from it are allowed (front
//   bumper: both wheels <= 0; rear bumper: both wheels >= 0; both bumpers: nothing). The hit
//   itself zeroes the output and ends any run; backing away needs a fresh operator command.
// - Low battery: the bus voltage is low-pass filtered (time constant battery_filter_ns); below
//   low_battery_v it ends an automated run and refuses new runs until it is back above
//   low_battery_v + battery_hysteresis_v. Teleop stays allowed so the operator can drive the
//   cart to its charger.
// - E-stop and drive faults latch: Rearm() (refused while the e-stop line is still pressed or
//   the drive still reports a fault) leads to kDisarmed, and motion then needs a fresh Enable().
//
// Thread-safety: the input methods and Cycle() are bound to one thread (the control loop).
// events(), EventsSince(), counters() and snapshot() may be called from any thread (the API
// server): the event log and counters sit behind a mutex. The event sink runs on the control
// thread, inside the input method or Cycle() that raised the event.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/hal/gpio_lines.hpp"
#include "soi/common/hal/motor_drive.hpp"

namespace soi::cart::safety {

enum class SafetyState {
  kDisarmed,  // not enabled: no motion; Enable() leads out
  kEnabled,   // enabled and holding still (no motion requested)
  kMoving,    // a command is being passed through
  kStopped,   // enabled, stopped by a non-latching condition (reason()); a fresh command resumes
  kEstopLatched,  // an e-stop happened: Rearm() then Enable()
  kFault,         // the drive failed: clear it, Rearm() then Enable()
};
std::string_view SafetyStateName(SafetyState s);

enum class StopReason {
  kNone,
  kDeadman,            // no fresh command within the deadman timeout
  kDeadmanReleased,    // the operator let go of the deadman
  kAuthorityLost,      // no operator holds control authority
  kBumperFront,        // front bumper pressed
  kBumperRear,         // rear bumper pressed
  kEstopGpio,          // the e-stop button
  kGpioLost,           // the GPIO lines (e-stop, bumpers) cannot be read
  kEstopConsole,       // the console's e-stop
  kDriveWriteFailed,   // a Modbus write to the wheels failed
  kDriveFault,         // the drive reports fault bits or a latched fault
  kLowBattery,         // the filtered bus voltage is low
  kStopRequest,        // another component asked to stop (disk full, daemon shutdown)
  kRunUnsupervised,    // an automated run lost its supervision (console link, deadman)
  kRunCommandTimeout,  // the run's follower stopped producing commands
  kRunEnded,           // the run ended normally (EndRun)
  kDisabled,           // Disable() was called
};
std::string_view StopReasonName(StopReason r);

enum class EventKind {
  kEnabled,
  kEnableRefused,
  kDisabled,
  kEstop,
  kEstopReleased,
  kRearmed,
  kRearmRefused,
  kDeadmanExpired,
  kCommandRefused,  // stale sequence, no authority, during a run, not finite, not enabled
  kBumperPressed,
  kBumperReleased,
  kGpioLost,      // the e-stop and bumper lines cannot be read: latched as an e-stop
  kGpioRestored,  // they can be read again
  kDriveWriteFailed,
  kDriveFault,
  kDriveFaultCleared,
  kLowBattery,
  kBatteryRecovered,
  kStopRequested,
  kAuthorityGranted,
  kAuthorityLost,
  kRunStarted,
  kRunRefused,
  kRunEnded,
};
std::string_view EventKindName(EventKind k);

enum class EventSource { kSupervisor, kGpio, kConsole, kGamepad, kDrive, kBattery, kRun, kOther };
std::string_view EventSourceName(EventSource s);

struct SafetyEvent {
  std::uint64_t id = 0;  // 1, 2, 3, ... in the order raised
  std::int64_t stamp_ns = 0;
  EventKind kind = EventKind::kEnabled;
  EventSource source = EventSource::kSupervisor;
  StopReason reason = StopReason::kNone;  // the stop it caused, when it caused one
  std::string text;                       // for people: what happened and why
};

struct SafetyConfig {
  std::int64_t deadman_timeout_ns = 500 * kNanosPerMilli;
  // The drive's communication watchdog set at enable must be on (> 0) and at most this.
  int max_drive_watchdog_ms = 1000;
  double max_wheel_rad_s = 10.0;  // commands are clamped to +- this
  double low_battery_v = 22.0;
  double battery_hysteresis_v = 1.0;
  std::int64_t battery_filter_ns = 2 * kNanosPerSecond;  // low-pass time constant
  // What supervises an automated run besides its own command stream.
  bool run_requires_console_link = true;
  std::int64_t console_link_timeout_ns = 1 * kNanosPerSecond;
  bool run_requires_gamepad_deadman = false;
  std::size_t event_capacity = 256;  // ring of the latest events
  // Refused commands raise at most one event per this interval (all are counted).
  std::int64_t refused_event_interval_ns = 1 * kNanosPerSecond;

  // Ok, or InvalidArgument naming the field and what it must be.
  Status Validate() const;
};

enum class CommandSource { kConsole, kGamepad };

struct OperatorCommand {
  std::uint64_t sequence = 0;  // strictly increasing per authority holder
  hal::WheelSpeeds wheels;
  bool deadman = false;  // the deadman is held
  CommandSource source = CommandSource::kConsole;
};

// What the control loop must do this cycle.
struct CycleOutput {
  hal::WheelSpeeds command;     // write this (zero unless motion is allowed)
  bool motion_allowed = false;  // command is the requested one (possibly clamped)
  bool emergency_stop = false;  // call MotorDrive::EmergencyStop now (once per e-stop)
  bool drive_enabled = false;   // false: keep the drive disabled / deactivate it
  bool end_run = false;         // the automated run must end now (once); see end_run_reason
  StopReason end_run_reason = StopReason::kNone;
  SafetyState state = SafetyState::kDisarmed;
  StopReason reason = StopReason::kNone;  // why stopped / latched / faulted
};

struct SafetyCounters {
  std::uint64_t cycles = 0;
  std::uint64_t commands_accepted = 0;
  std::uint64_t commands_refused = 0;
  std::uint64_t estops = 0;
  std::uint64_t deadman_expiries = 0;
  std::uint64_t bumper_hits = 0;
  std::uint64_t gpio_losses = 0;
  std::uint64_t drive_write_failures = 0;
  std::uint64_t drive_faults = 0;
  std::uint64_t stop_requests = 0;
  std::uint64_t runs_started = 0;
  std::uint64_t runs_ended = 0;
  std::uint64_t events = 0;          // raised in total
  std::uint64_t events_dropped = 0;  // pushed out of the ring
};

struct SafetySnapshot {
  SafetyState state = SafetyState::kDisarmed;
  StopReason reason = StopReason::kNone;
  bool estop_line_active = false;
  bool bumper_front = false;
  bool bumper_rear = false;
  bool gpio_lost = false;
  bool run_active = false;
  bool authority = false;
  bool battery_low = false;
  double battery_filtered_v = 0;
};

// An EventSink that writes each event to the "cart.safety" logger (warn for stops, info else).
std::function<void(const SafetyEvent&)> LoggingEventSink();

class SafetySupervisor {
 public:
  using EventSink = std::function<void(const SafetyEvent&)>;

  // `config` must be valid (Validate()); an invalid one is replaced by the defaults and an
  // event says so. Prefer Create().
  SafetySupervisor(const Clock& clock, const SafetyConfig& config, EventSink sink = {});
  static Result<std::unique_ptr<SafetySupervisor>> Create(const Clock& clock,
                                                          const SafetyConfig& config,
                                                          EventSink sink = {});

  // --- operator
  // Returns whether the command was accepted (fresh, finite, authority held, no run active).
  bool OnOperatorCommand(const OperatorCommand& command);
  // A new holder starts its own sequence numbers; losing authority stops teleop motion.
  void SetControlAuthority(bool held);
  // The console link is alive (a heartbeat or any message from the console).
  void OnConsoleHeartbeat();
  // The gamepad's deadman button, for runs that require it (and for gamepad teleop it comes
  // with each command).
  void OnGamepadDeadman(bool held);

  // --- lifecycle
  // kDisarmed -> kEnabled. `drive_watchdog_ms` is what the drive's communication watchdog is
  // set to at this enable; refused when off or above max_drive_watchdog_ms.
  Status Enable(int drive_watchdog_ms);
  void Disable();
  // Clears an e-stop latch or a fault once its cause is gone: -> kDisarmed.
  Status Rearm();
  void ConsoleEstop(std::string_view why);

  // --- automated run
  Status StartRun();
  void EndRun();
  // The follower's command for this cycle.
  void OnRunCommand(const hal::WheelSpeeds& wheels);

  // --- devices
  void OnGpioEvent(const hal::GpioEvent& event);
  // The GPIO backend's health, each cycle: a failed read or wait means the e-stop and bumpers
  // are unknown, which latches the cart as an e-stop does (fail safe). Re-arm is refused until
  // a read succeeds again; the lines' levels then come as events.
  void OnGpioHealth(const Status& status);
  void OnDriveFeedback(const hal::DriveFeedback& feedback);
  // The result of the wheel write the loop just did (ok or the backend's error).
  void OnDriveWriteResult(const Status& status);
  // MotorDrive::latched_fault(), polled each cycle.
  void OnDriveLatchedFault(const Status& fault);
  // Disk full, shutdown, ...: stops motion and ends any run.
  void RequestStop(EventSource source, std::string_view why);

  // The decision for this cycle, at clock.NowNs().
  CycleOutput Cycle();

  SafetyState state() const { return state_; }
  StopReason reason() const { return reason_; }
  bool run_active() const { return run_active_; }
  bool gpio_lost() const { return gpio_lost_; }

  // --- any thread
  std::vector<SafetyEvent> events() const;
  // Events with id > after_id still in the ring (for the API's incremental polling).
  std::vector<SafetyEvent> EventsSince(std::uint64_t after_id) const;
  SafetyCounters counters() const;
  SafetySnapshot snapshot() const;

 private:
  void Raise(EventKind kind, EventSource source, StopReason reason, std::string text);
  void Refuse(std::string text);
  void Latch(SafetyState state, StopReason reason);
  void StopMotion(StopReason reason);
  void StopRun(StopReason reason, std::string text, bool notify);
  bool Enabled() const;
  bool BumperAllows(const hal::WheelSpeeds& w) const;
  hal::WheelSpeeds Clamp(const hal::WheelSpeeds& w) const;
  void PublishSnapshot();
  template <typename F>
  void Count(F f) {
    std::lock_guard lock(mu_);
    f(counters_);
  }

  const Clock& clock_;
  SafetyConfig config_;
  EventSink sink_;

  SafetyState state_ = SafetyState::kDisarmed;
  StopReason reason_ = StopReason::kNone;
  // Teleop
  bool authority_ = false;
  bool have_sequence_ = false;
  std::uint64_t last_sequence_ = 0;
  bool have_command_ = false;
  OperatorCommand command_;
  std::int64_t command_ns_ = 0;
  bool deadman_reported_ = false;
  bool gamepad_deadman_ = false;
  std::int64_t console_ns_ = 0;
  bool console_seen_ = false;
  std::int64_t last_refused_event_ns_ = 0;
  bool refused_event_raised_ = false;
  // Run
  bool run_active_ = false;
  bool have_run_command_ = false;
  hal::WheelSpeeds run_command_;
  std::int64_t run_command_ns_ = 0;
  std::int64_t run_start_ns_ = 0;
  bool pending_end_run_ = false;
  StopReason pending_end_reason_ = StopReason::kNone;
  // Devices
  bool estop_line_ = false;
  bool gpio_lost_ = false;
  bool pending_estop_ = false;
  bool bumper_front_ = false, bumper_rear_ = false;
  bool drive_fault_ = false;  // the drive still reports a fault
  bool battery_low_ = false;
  bool have_battery_ = false;
  double battery_v_ = 0;
  std::int64_t battery_ns_ = 0;

  mutable std::mutex mu_;  // guards the members below
  std::deque<SafetyEvent> ring_;
  std::uint64_t next_event_id_ = 1;
  SafetyCounters counters_;
  SafetySnapshot snapshot_;
};

}  // namespace soi::cart::safety
