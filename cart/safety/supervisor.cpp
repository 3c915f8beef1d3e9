#include "soi/cart/safety/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include "soi/common/core/log.hpp"

namespace soi::cart::safety {

std::string_view SafetyStateName(SafetyState s) {
  switch (s) {
    case SafetyState::kDisarmed: return "disarmed";
    case SafetyState::kEnabled: return "enabled";
    case SafetyState::kMoving: return "moving";
    case SafetyState::kStopped: return "stopped";
    case SafetyState::kEstopLatched: return "estop_latched";
    case SafetyState::kFault: return "fault";
  }
  return "unknown";
}

std::string_view StopReasonName(StopReason r) {
  switch (r) {
    case StopReason::kNone: return "none";
    case StopReason::kDeadman: return "deadman";
    case StopReason::kDeadmanReleased: return "deadman_released";
    case StopReason::kAuthorityLost: return "authority_lost";
    case StopReason::kBumperFront: return "bumper_front";
    case StopReason::kBumperRear: return "bumper_rear";
    case StopReason::kEstopGpio: return "estop_gpio";
    case StopReason::kGpioLost: return "gpio_lost";
    case StopReason::kEstopConsole: return "estop_console";
    case StopReason::kDriveWriteFailed: return "drive_write_failed";
    case StopReason::kDriveFault: return "drive_fault";
    case StopReason::kLowBattery: return "low_battery";
    case StopReason::kStopRequest: return "stop_request";
    case StopReason::kRunUnsupervised: return "run_unsupervised";
    case StopReason::kRunCommandTimeout: return "run_command_timeout";
    case StopReason::kRunEnded: return "run_ended";
    case StopReason::kDisabled: return "disabled";
  }
  return "unknown";
}

std::string_view EventKindName(EventKind k) {
  switch (k) {
    case EventKind::kEnabled: return "enabled";
    case EventKind::kEnableRefused: return "enable_refused";
    case EventKind::kDisabled: return "disabled";
    case EventKind::kEstop: return "estop";
    case EventKind::kEstopReleased: return "estop_released";
    case EventKind::kRearmed: return "rearmed";
    case EventKind::kRearmRefused: return "rearm_refused";
    case EventKind::kDeadmanExpired: return "deadman_expired";
    case EventKind::kCommandRefused: return "command_refused";
    case EventKind::kBumperPressed: return "bumper_pressed";
    case EventKind::kBumperReleased: return "bumper_released";
    case EventKind::kGpioLost: return "gpio_lost";
    case EventKind::kGpioRestored: return "gpio_restored";
    case EventKind::kDriveWriteFailed: return "drive_write_failed";
    case EventKind::kDriveFault: return "drive_fault";
    case EventKind::kDriveFaultCleared: return "drive_fault_cleared";
    case EventKind::kLowBattery: return "low_battery";
    case EventKind::kBatteryRecovered: return "battery_recovered";
    case EventKind::kStopRequested: return "stop_requested";
    case EventKind::kAuthorityGranted: return "authority_granted";
    case EventKind::kAuthorityLost: return "authority_lost";
    case EventKind::kRunStarted: return "run_started";
    case EventKind::kRunRefused: return "run_refused";
    case EventKind::kRunEnded: return "run_ended";
  }
  return "unknown";
}

std::string_view EventSourceName(EventSource s) {
  switch (s) {
    case EventSource::kSupervisor: return "supervisor";
    case EventSource::kGpio: return "gpio";
    case EventSource::kConsole: return "console";
    case EventSource::kGamepad: return "gamepad";
    case EventSource::kDrive: return "drive";
    case EventSource::kBattery: return "battery";
    case EventSource::kRun: return "run";
    case EventSource::kOther: return "other";
  }
  return "unknown";
}

Status SafetyConfig::Validate() const {
  if (deadman_timeout_ns <= 0) return InvalidArgument("deadman_timeout_ns: expected > 0");
  if (max_drive_watchdog_ms <= 0) return InvalidArgument("max_drive_watchdog_ms: expected > 0");
  if (!(max_wheel_rad_s > 0) || !std::isfinite(max_wheel_rad_s))
    return InvalidArgument("max_wheel_rad_s: expected a finite number > 0");
  if (!std::isfinite(low_battery_v) || low_battery_v < 0)
    return InvalidArgument("low_battery_v: expected a finite number >= 0");
  if (!std::isfinite(battery_hysteresis_v) || battery_hysteresis_v < 0)
    return InvalidArgument("battery_hysteresis_v: expected a finite number >= 0");
  if (battery_filter_ns < 0) return InvalidArgument("battery_filter_ns: expected >= 0");
  if (console_link_timeout_ns <= 0) return InvalidArgument("console_link_timeout_ns: expected > 0");
  if (event_capacity == 0) return InvalidArgument("event_capacity: expected > 0");
  if (refused_event_interval_ns < 0)
    return InvalidArgument("refused_event_interval_ns: expected >= 0");
  return Status::Ok();
}

std::function<void(const SafetyEvent&)> LoggingEventSink() {
  auto log = GetLogger("cart.safety");
  return [log](const SafetyEvent& e) {
    const bool stop = e.reason != StopReason::kNone;
    log->log(stop ? spdlog::level::warn : spdlog::level::info, "safety #{} {} ({}{}{}): {}", e.id,
             EventKindName(e.kind), EventSourceName(e.source), stop ? ", stop: " : "",
             stop ? StopReasonName(e.reason) : std::string_view(), e.text);
  };
}

SafetySupervisor::SafetySupervisor(const Clock& clock, const SafetyConfig& config, EventSink sink)
    : clock_(clock), config_(config), sink_(std::move(sink)) {
  if (const Status st = config_.Validate(); !st.ok()) {
    config_ = SafetyConfig{};
    Raise(EventKind::kDisabled, EventSource::kSupervisor, StopReason::kNone,
          "invalid safety config replaced by the defaults: " + st.message());
  }
  PublishSnapshot();
}

Result<std::unique_ptr<SafetySupervisor>> SafetySupervisor::Create(const Clock& clock,
                                                                   const SafetyConfig& config,
                                                                   EventSink sink) {
  SOI_RETURN_IF_ERROR(config.Validate().WithContext("safety config"));
  return std::make_unique<SafetySupervisor>(clock, config, std::move(sink));
}

// ------------------------------------------------------------------ helpers

void SafetySupervisor::Raise(EventKind kind, EventSource source, StopReason reason,
                             std::string text) {
  SafetyEvent e;
  e.stamp_ns = clock_.NowNs();
  e.kind = kind;
  e.source = source;
  e.reason = reason;
  e.text = std::move(text);
  {
    std::lock_guard lock(mu_);
    e.id = next_event_id_++;
    ring_.push_back(e);
    ++counters_.events;
    while (ring_.size() > config_.event_capacity) {
      ring_.pop_front();
      ++counters_.events_dropped;
    }
  }
  if (sink_) sink_(e);
}

void SafetySupervisor::Refuse(std::string text) {
  Count([](SafetyCounters& c) { ++c.commands_refused; });
  const std::int64_t now = clock_.NowNs();
  // Every refusal is counted; events are rate-limited so a flood cannot flush the ring.
  if (refused_event_raised_ && now - last_refused_event_ns_ < config_.refused_event_interval_ns)
    return;
  refused_event_raised_ = true;
  last_refused_event_ns_ = now;
  Raise(EventKind::kCommandRefused, EventSource::kSupervisor, StopReason::kNone, std::move(text));
}

bool SafetySupervisor::Enabled() const {
  return state_ == SafetyState::kEnabled || state_ == SafetyState::kMoving ||
         state_ == SafetyState::kStopped;
}

void SafetySupervisor::StopMotion(StopReason reason) {
  if (!Enabled()) return;
  state_ = SafetyState::kStopped;
  reason_ = reason;
  // The command that was moving the cart is spent: motion needs a fresh one.
  have_command_ = false;
  have_run_command_ = false;
}

void SafetySupervisor::StopRun(StopReason reason, std::string text, bool notify) {
  if (!run_active_) return;
  run_active_ = false;
  have_run_command_ = false;
  if (notify) {
    pending_end_run_ = true;
    pending_end_reason_ = reason;
  }
  Count([](SafetyCounters& c) { ++c.runs_ended; });
  Raise(EventKind::kRunEnded, EventSource::kRun, reason, std::move(text));
}

void SafetySupervisor::Latch(SafetyState state, StopReason reason) {
  StopRun(reason, std::string("run ended: ") + std::string(StopReasonName(reason)), true);
  state_ = state;
  reason_ = reason;
  have_command_ = false;
  have_run_command_ = false;
  if (state == SafetyState::kEstopLatched) pending_estop_ = true;
}

bool SafetySupervisor::BumperAllows(const hal::WheelSpeeds& w) const {
  if (bumper_front_ && bumper_rear_) return false;
  if (bumper_front_) return w.left <= 0 && w.right <= 0;
  if (bumper_rear_) return w.left >= 0 && w.right >= 0;
  return true;
}

hal::WheelSpeeds SafetySupervisor::Clamp(const hal::WheelSpeeds& w) const {
  const double m = config_.max_wheel_rad_s;
  return {std::clamp(w.left, -m, m), std::clamp(w.right, -m, m)};
}

void SafetySupervisor::PublishSnapshot() {
  std::lock_guard lock(mu_);
  snapshot_.state = state_;
  snapshot_.reason = reason_;
  snapshot_.estop_line_active = estop_line_;
  snapshot_.bumper_front = bumper_front_;
  snapshot_.bumper_rear = bumper_rear_;
  snapshot_.gpio_lost = gpio_lost_;
  snapshot_.run_active = run_active_;
  snapshot_.authority = authority_;
  snapshot_.battery_low = battery_low_;
  snapshot_.battery_filtered_v = battery_v_;
}

// ------------------------------------------------------------------ operator

bool SafetySupervisor::OnOperatorCommand(const OperatorCommand& command) {
  if (!authority_) {
    Refuse("drive command refused: no control authority");
    return false;
  }
  if (!std::isfinite(command.wheels.left) || !std::isfinite(command.wheels.right)) {
    Refuse("drive command " + std::to_string(command.sequence) +
           " refused: wheel speeds must be finite");
    return false;
  }
  if (have_sequence_ && command.sequence <= last_sequence_) {
    Refuse("drive command refused: sequence " + std::to_string(command.sequence) +
           " is stale or out of order (last accepted " + std::to_string(last_sequence_) + ")");
    return false;
  }
  if (run_active_) {
    Refuse("drive command " + std::to_string(command.sequence) +
           " refused: an automated run is active");
    return false;
  }
  if (!Enabled()) {
    Refuse("drive command " + std::to_string(command.sequence) + " refused: the cart is " +
           std::string(SafetyStateName(state_)) + ", not enabled");
    return false;
  }
  have_sequence_ = true;
  last_sequence_ = command.sequence;
  command_ = command;
  command_ns_ = clock_.NowNs();
  have_command_ = true;
  if (command.source == CommandSource::kGamepad) gamepad_deadman_ = command.deadman;
  Count([](SafetyCounters& c) { ++c.commands_accepted; });
  return true;
}

void SafetySupervisor::SetControlAuthority(bool held) {
  if (held == authority_) return;
  authority_ = held;
  // A new holder numbers its own commands; nothing from the previous holder carries over.
  have_sequence_ = false;
  have_command_ = false;
  if (held) {
    Raise(EventKind::kAuthorityGranted, EventSource::kConsole, StopReason::kNone,
          "an operator took control authority");
  } else {
    const bool stops = Enabled() && !run_active_;
    if (stops) StopMotion(StopReason::kAuthorityLost);
    Raise(EventKind::kAuthorityLost, EventSource::kConsole,
          stops ? StopReason::kAuthorityLost : StopReason::kNone,
          "control authority released or lost");
  }
}

void SafetySupervisor::OnConsoleHeartbeat() {
  console_seen_ = true;
  console_ns_ = clock_.NowNs();
}

void SafetySupervisor::OnGamepadDeadman(bool held) {
  gamepad_deadman_ = held;
}

// ------------------------------------------------------------------ lifecycle

Status SafetySupervisor::Enable(int drive_watchdog_ms) {
  auto refuse = [&](const std::string& why) {
    Raise(EventKind::kEnableRefused, EventSource::kSupervisor, StopReason::kNone,
          "enable refused: " + why);
    return FailedPrecondition("enable refused: " + why);
  };
  if (Enabled()) return Status::Ok();
  if (state_ == SafetyState::kEstopLatched || state_ == SafetyState::kFault) {
    return refuse("the cart is " + std::string(SafetyStateName(state_)) + " (" +
                  std::string(StopReasonName(reason_)) + "); re-arm first");
  }
  if (estop_line_) return refuse("the e-stop button is pressed");
  if (gpio_lost_) return refuse("the GPIO lines (e-stop, bumpers) cannot be read");
  if (drive_fault_) return refuse("the drive reports a fault");
  if (drive_watchdog_ms <= 0 || drive_watchdog_ms > config_.max_drive_watchdog_ms) {
    return refuse("drive watchdog " + std::to_string(drive_watchdog_ms) + " ms: expected 1 .. " +
                  std::to_string(config_.max_drive_watchdog_ms) +
                  " ms so the wheels stop if the daemon dies");
  }
  state_ = SafetyState::kEnabled;
  reason_ = StopReason::kNone;
  have_command_ = false;
  Raise(EventKind::kEnabled, EventSource::kSupervisor, StopReason::kNone,
        "enabled with drive watchdog " + std::to_string(drive_watchdog_ms) + " ms");
  PublishSnapshot();
  return Status::Ok();
}

void SafetySupervisor::Disable() {
  if (!Enabled()) return;
  StopRun(StopReason::kDisabled, "run ended: disabled", true);
  state_ = SafetyState::kDisarmed;
  reason_ = StopReason::kDisabled;
  have_command_ = false;
  Raise(EventKind::kDisabled, EventSource::kSupervisor, StopReason::kDisabled, "disabled");
  PublishSnapshot();
}

Status SafetySupervisor::Rearm() {
  auto refuse = [&](const std::string& why) {
    Raise(EventKind::kRearmRefused, EventSource::kSupervisor, StopReason::kNone,
          "re-arm refused: " + why);
    return FailedPrecondition("re-arm refused: " + why);
  };
  if (state_ != SafetyState::kEstopLatched && state_ != SafetyState::kFault)
    return refuse("nothing is latched (the cart is " + std::string(SafetyStateName(state_)) + ")");
  if (estop_line_) return refuse("the e-stop button is still pressed");
  if (gpio_lost_) return refuse("the GPIO lines (e-stop, bumpers) still cannot be read");
  if (drive_fault_) return refuse("the drive still reports a fault; clear it first");
  state_ = SafetyState::kDisarmed;
  const StopReason was = reason_;
  reason_ = StopReason::kNone;
  Raise(EventKind::kRearmed, EventSource::kSupervisor, StopReason::kNone,
        "re-armed after " + std::string(StopReasonName(was)) + "; enable to move");
  PublishSnapshot();
  return Status::Ok();
}

void SafetySupervisor::ConsoleEstop(std::string_view why) {
  Count([](SafetyCounters& c) { ++c.estops; });
  Latch(SafetyState::kEstopLatched, StopReason::kEstopConsole);
  Raise(EventKind::kEstop, EventSource::kConsole, StopReason::kEstopConsole,
        "console e-stop: " + std::string(why));
  PublishSnapshot();
}

// ------------------------------------------------------------------ automated run

Status SafetySupervisor::StartRun() {
  auto refuse = [&](const std::string& why) {
    Raise(EventKind::kRunRefused, EventSource::kRun, StopReason::kNone, "run refused: " + why);
    return FailedPrecondition("run refused: " + why);
  };
  const std::int64_t now = clock_.NowNs();
  if (run_active_) return refuse("a run is already active");
  if (!Enabled())
    return refuse("the cart is " + std::string(SafetyStateName(state_)) + ", not enabled");
  if (state_ == SafetyState::kMoving) return refuse("the cart is moving under teleop");
  if (battery_low_) return refuse("the battery is low");
  if (bumper_front_ || bumper_rear_) return refuse("a bumper is pressed");
  if (config_.run_requires_console_link &&
      (!console_seen_ || now - console_ns_ >= config_.console_link_timeout_ns))
    return refuse("the console link is not alive");
  if (config_.run_requires_gamepad_deadman && !gamepad_deadman_)
    return refuse("the gamepad deadman is not held");
  run_active_ = true;
  run_start_ns_ = now;
  have_run_command_ = false;
  have_command_ = false;
  state_ = SafetyState::kEnabled;
  reason_ = StopReason::kNone;
  Count([](SafetyCounters& c) { ++c.runs_started; });
  Raise(EventKind::kRunStarted, EventSource::kRun, StopReason::kNone, "automated run started");
  PublishSnapshot();
  return Status::Ok();
}

void SafetySupervisor::EndRun() {
  if (!run_active_) return;
  StopRun(StopReason::kRunEnded, "run ended", false);
  if (state_ == SafetyState::kMoving) {
    state_ = SafetyState::kEnabled;
    reason_ = StopReason::kNone;
  }
  PublishSnapshot();
}

void SafetySupervisor::OnRunCommand(const hal::WheelSpeeds& wheels) {
  if (!run_active_) {
    Refuse("run command refused: no automated run is active");
    return;
  }
  if (!std::isfinite(wheels.left) || !std::isfinite(wheels.right)) {
    Refuse("run command refused: wheel speeds must be finite");
    return;
  }
  run_command_ = wheels;
  run_command_ns_ = clock_.NowNs();
  have_run_command_ = true;
}

// ------------------------------------------------------------------ devices

void SafetySupervisor::OnGpioEvent(const hal::GpioEvent& event) {
  switch (event.line) {
    case hal::InputLine::kEstop:
      if (event.active == estop_line_) return;
      estop_line_ = event.active;
      if (event.active) {
        Count([](SafetyCounters& c) { ++c.estops; });
        Latch(SafetyState::kEstopLatched, StopReason::kEstopGpio);
        Raise(EventKind::kEstop, EventSource::kGpio, StopReason::kEstopGpio,
              "e-stop button pressed");
      } else {
        Raise(EventKind::kEstopReleased, EventSource::kGpio, StopReason::kNone,
              "e-stop button released; re-arm and enable to move");
      }
      break;
    case hal::InputLine::kBumperFront:
    case hal::InputLine::kBumperRear: {
      const bool front = event.line == hal::InputLine::kBumperFront;
      bool& line = front ? bumper_front_ : bumper_rear_;
      if (event.active == line) return;
      line = event.active;
      const StopReason why = front ? StopReason::kBumperFront : StopReason::kBumperRear;
      const std::string name = front ? "front" : "rear";
      if (event.active) {
        Count([](SafetyCounters& c) { ++c.bumper_hits; });
        StopRun(why, "run ended: " + name + " bumper", true);
        StopMotion(why);
        Raise(EventKind::kBumperPressed, EventSource::kGpio, why,
              name + " bumper pressed; only backing away is allowed");
      } else {
        Raise(EventKind::kBumperReleased, EventSource::kGpio, StopReason::kNone,
              name + " bumper released");
      }
      break;
    }
  }
  PublishSnapshot();
}

void SafetySupervisor::OnGpioHealth(const Status& status) {
  if (status.ok() == !gpio_lost_) return;
  gpio_lost_ = !status.ok();
  if (gpio_lost_) {
    Count([](SafetyCounters& c) { ++c.gpio_losses; });
    Latch(SafetyState::kEstopLatched, StopReason::kGpioLost);
    Raise(EventKind::kGpioLost, EventSource::kGpio, StopReason::kGpioLost,
          "GPIO lost (" + status.message() +
              "): the e-stop and bumpers cannot be read; stopped and latched until GPIO is back "
              "and the cart is re-armed");
  } else {
    Raise(EventKind::kGpioRestored, EventSource::kGpio, StopReason::kNone,
          "GPIO back; re-arm and enable to move");
  }
  PublishSnapshot();
}

void SafetySupervisor::OnDriveFeedback(const hal::DriveFeedback& feedback) {
  if (feedback.left_faults != 0 || feedback.right_faults != 0) {
    const bool first = !drive_fault_;
    drive_fault_ = true;
    if (first) {
      Count([](SafetyCounters& c) { ++c.drive_faults; });
      if (state_ != SafetyState::kEstopLatched) Latch(SafetyState::kFault, StopReason::kDriveFault);
      Raise(EventKind::kDriveFault, EventSource::kDrive, StopReason::kDriveFault,
            "drive fault bits: left 0x" + std::to_string(feedback.left_faults) + ", right 0x" +
                std::to_string(feedback.right_faults));
    }
  }
  // Battery: first-order low-pass on the bus voltage, so a current spike does not end a run.
  const double v = feedback.bus_voltage;
  if (std::isfinite(v) && v > 0) {
    const std::int64_t now = clock_.NowNs();
    if (!have_battery_ || config_.battery_filter_ns == 0) {
      battery_v_ = v;
    } else {
      const double dt = static_cast<double>(std::max<std::int64_t>(0, now - battery_ns_));
      const double alpha = 1.0 - std::exp(-dt / static_cast<double>(config_.battery_filter_ns));
      battery_v_ += alpha * (v - battery_v_);
    }
    have_battery_ = true;
    battery_ns_ = now;
    if (!battery_low_ && battery_v_ < config_.low_battery_v) {
      battery_low_ = true;
      const std::string text = "battery low: " + std::to_string(battery_v_) + " V (filtered) < " +
                               std::to_string(config_.low_battery_v) + " V";
      const bool ends = run_active_;
      StopRun(StopReason::kLowBattery, "run ended: " + text, true);
      if (ends) StopMotion(StopReason::kLowBattery);
      Raise(EventKind::kLowBattery, EventSource::kBattery, StopReason::kLowBattery, text);
    } else if (battery_low_ && battery_v_ > config_.low_battery_v + config_.battery_hysteresis_v) {
      battery_low_ = false;
      Raise(EventKind::kBatteryRecovered, EventSource::kBattery, StopReason::kNone,
            "battery recovered: " + std::to_string(battery_v_) + " V");
    }
  }
  PublishSnapshot();
}

void SafetySupervisor::OnDriveWriteResult(const Status& status) {
  if (status.ok()) return;
  Count([](SafetyCounters& c) { ++c.drive_write_failures; });
  drive_fault_ = true;  // the backend latched it too; OnDriveLatchedFault(ok) clears
  if (state_ != SafetyState::kEstopLatched && state_ != SafetyState::kFault)
    Latch(SafetyState::kFault, StopReason::kDriveWriteFailed);
  Raise(EventKind::kDriveWriteFailed, EventSource::kDrive, StopReason::kDriveWriteFailed,
        "wheel write failed, both wheels stopped: " + status.ToString());
  PublishSnapshot();
}

void SafetySupervisor::OnDriveLatchedFault(const Status& fault) {
  if (fault.ok()) {
    if (drive_fault_) {
      drive_fault_ = false;
      Raise(EventKind::kDriveFaultCleared, EventSource::kDrive, StopReason::kNone,
            "the drive reports no fault; re-arm and enable to move");
    }
    PublishSnapshot();
    return;
  }
  if (drive_fault_) return;
  drive_fault_ = true;
  Count([](SafetyCounters& c) { ++c.drive_faults; });
  if (state_ != SafetyState::kEstopLatched) Latch(SafetyState::kFault, StopReason::kDriveFault);
  Raise(EventKind::kDriveFault, EventSource::kDrive, StopReason::kDriveFault,
        "drive fault latched: " + fault.ToString());
  PublishSnapshot();
}

void SafetySupervisor::RequestStop(EventSource source, std::string_view why) {
  Count([](SafetyCounters& c) { ++c.stop_requests; });
  StopRun(StopReason::kStopRequest, "run ended: " + std::string(why), true);
  StopMotion(StopReason::kStopRequest);
  Raise(EventKind::kStopRequested, source, StopReason::kStopRequest,
        "stop requested: " + std::string(why));
  PublishSnapshot();
}

// ------------------------------------------------------------------ the cycle

CycleOutput SafetySupervisor::Cycle() {
  const std::int64_t now = clock_.NowNs();
  const std::int64_t timeout = config_.deadman_timeout_ns;
  CycleOutput out;
  Count([](SafetyCounters& c) { ++c.cycles; });

  if (Enabled()) {
    std::optional<hal::WheelSpeeds> wanted;
    if (run_active_) {
      const bool link_ok = !config_.run_requires_console_link ||
                           (console_seen_ && now - console_ns_ < config_.console_link_timeout_ns);
      const bool deadman_ok = !config_.run_requires_gamepad_deadman || gamepad_deadman_;
      const std::int64_t last = have_run_command_ ? run_command_ns_ : run_start_ns_;
      if (!link_ok || !deadman_ok) {
        const std::string why =
            !link_ok ? "the console link is lost" : "the gamepad deadman is released";
        StopRun(StopReason::kRunUnsupervised, "run ended: " + why, true);
        StopMotion(StopReason::kRunUnsupervised);
      } else if (now - last >= timeout) {
        Count([](SafetyCounters& c) { ++c.deadman_expiries; });
        StopRun(StopReason::kRunCommandTimeout,
                "run ended: no follower command for " +
                    std::to_string((now - last) / kNanosPerMilli) + " ms",
                true);
        StopMotion(StopReason::kRunCommandTimeout);
      } else if (have_run_command_) {
        wanted = run_command_;
      }
    } else if (have_command_) {
      if (now - command_ns_ >= timeout) {
        Count([](SafetyCounters& c) { ++c.deadman_expiries; });
        StopMotion(StopReason::kDeadman);
        Raise(EventKind::kDeadmanExpired, EventSource::kSupervisor, StopReason::kDeadman,
              "no fresh drive command for " + std::to_string((now - command_ns_) / kNanosPerMilli) +
                  " ms (last sequence " + std::to_string(last_sequence_) + ")");
      } else if (command_.deadman) {
        wanted = command_.wheels;
      } else if (state_ == SafetyState::kMoving) {
        state_ = SafetyState::kEnabled;
        reason_ = StopReason::kDeadmanReleased;
      }
    }
    if (wanted && BumperAllows(*wanted)) {
      out.command = Clamp(*wanted);
      out.motion_allowed = true;
      state_ = SafetyState::kMoving;
      reason_ = StopReason::kNone;
    } else if (state_ == SafetyState::kMoving) {
      state_ = SafetyState::kEnabled;
    }
    out.drive_enabled = true;
  }
  out.emergency_stop = pending_estop_;
  pending_estop_ = false;
  out.end_run = pending_end_run_;
  out.end_run_reason = pending_end_reason_;
  pending_end_run_ = false;
  pending_end_reason_ = StopReason::kNone;
  out.state = state_;
  out.reason = reason_;
  PublishSnapshot();
  return out;
}

// ------------------------------------------------------------------ any thread

std::vector<SafetyEvent> SafetySupervisor::events() const {
  std::lock_guard lock(mu_);
  return {ring_.begin(), ring_.end()};
}

std::vector<SafetyEvent> SafetySupervisor::EventsSince(std::uint64_t after_id) const {
  std::lock_guard lock(mu_);
  std::vector<SafetyEvent> out;
  for (const SafetyEvent& e : ring_)
    if (e.id > after_id) out.push_back(e);
  return out;
}

SafetyCounters SafetySupervisor::counters() const {
  std::lock_guard lock(mu_);
  return counters_;
}

SafetySnapshot SafetySupervisor::snapshot() const {
  std::lock_guard lock(mu_);
  return snapshot_;
}

}  // namespace soi::cart::safety
