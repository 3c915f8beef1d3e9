// The safety supervisor on a ManualClock: one test per row of docs/safety.md, the latency
// properties in simulated time, and randomized input sequences checked against the rule
// "while any stop condition is active the output command is zero".
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "soi/cart/safety/supervisor.hpp"

namespace soi::cart::safety {
namespace {

constexpr std::int64_t kMs = kNanosPerMilli;
constexpr std::int64_t kCycle = 10 * kMs;  // a 100 Hz control loop

hal::GpioEvent Gpio(hal::InputLine line, bool active) {
  return {line, active, 0};
}

class Supervisor : public ::testing::Test {
 protected:
  Supervisor() : sup_(clock_, Config()) {}
  static SafetyConfig Config() {
    SafetyConfig c;
    c.refused_event_interval_ns = 0;  // every refusal raises an event, so tests can see it
    return c;
  }
  // Authority held and enabled.
  void Ready() {
    sup_.SetControlAuthority(true);
    ASSERT_TRUE(sup_.Enable(500).ok());
  }
  bool Drive(double l, double r, bool deadman = true) {
    return sup_.OnOperatorCommand({++seq_, {l, r}, deadman, CommandSource::kConsole});
  }
  void Step(std::int64_t dt = kCycle) { clock_.AdvanceBy(dt); }
  bool HasEvent(EventKind kind) const {
    for (const SafetyEvent& e : sup_.events())
      if (e.kind == kind) return true;
    return false;
  }
  // A started automated run with its console link alive.
  void Run() {
    Ready();
    sup_.OnConsoleHeartbeat();
    ASSERT_TRUE(sup_.StartRun().ok());
  }

  ManualClock clock_{1'000 * kMs};
  SafetySupervisor sup_;
  std::uint64_t seq_ = 0;
};

// --- rows of docs/safety.md

TEST_F(Supervisor, StartsDisarmedAndRefusesMotion) {
  sup_.SetControlAuthority(true);
  EXPECT_FALSE(Drive(1, 1));
  const CycleOutput out = sup_.Cycle();
  EXPECT_EQ(out.state, SafetyState::kDisarmed);
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_FALSE(out.drive_enabled);
  EXPECT_EQ(out.command.left, 0);
  EXPECT_TRUE(HasEvent(EventKind::kCommandRefused));
}

TEST_F(Supervisor, EnableWithWatchdogArms) {
  ASSERT_TRUE(sup_.Enable(500).ok());
  const CycleOutput out = sup_.Cycle();
  EXPECT_EQ(out.state, SafetyState::kEnabled);
  EXPECT_TRUE(out.drive_enabled);
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_TRUE(HasEvent(EventKind::kEnabled));
}

TEST_F(Supervisor, EnableWithoutDriveWatchdogIsRefused) {
  const Status off = sup_.Enable(0);
  EXPECT_EQ(off.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(off.message().find("watchdog"), std::string::npos) << off.message();
  EXPECT_FALSE(sup_.Enable(5000).ok());
  EXPECT_EQ(sup_.Cycle().state, SafetyState::kDisarmed);
  EXPECT_TRUE(HasEvent(EventKind::kEnableRefused));
}

TEST_F(Supervisor, FreshCommandWithDeadmanMoves) {
  Ready();
  ASSERT_TRUE(Drive(1.5, -0.5));
  const CycleOutput out = sup_.Cycle();
  EXPECT_EQ(out.state, SafetyState::kMoving);
  EXPECT_TRUE(out.motion_allowed);
  EXPECT_EQ(out.command.left, 1.5);
  EXPECT_EQ(out.command.right, -0.5);
}

TEST_F(Supervisor, CommandIsClampedToMaxWheelSpeed) {
  Ready();
  ASSERT_TRUE(Drive(50, -50));
  const CycleOutput out = sup_.Cycle();
  EXPECT_EQ(out.command.left, 10.0);
  EXPECT_EQ(out.command.right, -10.0);
}

TEST_F(Supervisor, DeadmanReleasedHoldsStill) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  Step();
  ASSERT_TRUE(Drive(1, 1, /*deadman=*/false));
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_EQ(out.command.left, 0);
  EXPECT_EQ(out.state, SafetyState::kEnabled);
}

TEST_F(Supervisor, StaleOrOutOfOrderSequenceIsRefused) {
  Ready();
  ASSERT_TRUE(sup_.OnOperatorCommand({10, {1, 1}, true, CommandSource::kConsole}));
  EXPECT_FALSE(sup_.OnOperatorCommand({10, {2, 2}, true, CommandSource::kConsole}));
  EXPECT_FALSE(sup_.OnOperatorCommand({9, {3, 3}, true, CommandSource::kConsole}));
  const CycleOutput out = sup_.Cycle();
  EXPECT_EQ(out.command.left, 1);  // the refused ones changed nothing
  EXPECT_EQ(sup_.counters().commands_refused, 2u);
  bool named = false;
  for (const SafetyEvent& e : sup_.events()) {
    named |=
        e.text.find("sequence 9 is stale or out of order (last accepted 10)") != std::string::npos;
  }
  EXPECT_TRUE(named);
  // A stale command does not refresh the deadman.
  Step(400 * kMs);
  EXPECT_FALSE(sup_.OnOperatorCommand({10, {1, 1}, true, CommandSource::kConsole}));
  Step(100 * kMs);
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, CommandWithoutAuthorityIsRefused) {
  ASSERT_TRUE(sup_.Enable(500).ok());
  EXPECT_FALSE(Drive(1, 1));
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, NonFiniteCommandIsRefused) {
  Ready();
  EXPECT_FALSE(Drive(std::nan(""), 1));
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, AuthorityLostStops) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.SetControlAuthority(false);
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_EQ(out.state, SafetyState::kStopped);
  EXPECT_EQ(out.reason, StopReason::kAuthorityLost);
  // A new holder starts its own numbering.
  sup_.SetControlAuthority(true);
  EXPECT_TRUE(sup_.OnOperatorCommand({1, {1, 1}, true, CommandSource::kConsole}));
}

TEST_F(Supervisor, DeadmanExpiresExactlyAtTimeout) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  const std::int64_t t0 = clock_.NowNs();
  clock_.AdvanceTo(t0 + 500 * kMs - 1);
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  clock_.AdvanceTo(t0 + 500 * kMs);
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_EQ(out.command.left, 0);
  EXPECT_EQ(out.state, SafetyState::kStopped);
  EXPECT_EQ(out.reason, StopReason::kDeadman);
  EXPECT_TRUE(HasEvent(EventKind::kDeadmanExpired));
  EXPECT_EQ(sup_.counters().deadman_expiries, 1u);
}

TEST_F(Supervisor, FreshCommandResumesAfterDeadmanStop) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  Step(600 * kMs);
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
  ASSERT_TRUE(Drive(1, 1));
  const CycleOutput out = sup_.Cycle();
  EXPECT_TRUE(out.motion_allowed);
  EXPECT_EQ(out.state, SafetyState::kMoving);
}

TEST_F(Supervisor, GpioEstopLatchesAndStopsInTheSameCycle) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.OnGpioEvent(Gpio(hal::InputLine::kEstop, true));
  const CycleOutput out = sup_.Cycle();  // same instant: zero latency in simulated time
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_EQ(out.command.left, 0);
  EXPECT_EQ(out.command.right, 0);
  EXPECT_TRUE(out.emergency_stop);
  EXPECT_FALSE(out.drive_enabled);
  EXPECT_EQ(out.state, SafetyState::kEstopLatched);
  EXPECT_EQ(out.reason, StopReason::kEstopGpio);
  EXPECT_FALSE(sup_.Cycle().emergency_stop);  // once per e-stop
  // Fresh commands do nothing while latched, and releasing the button does not un-latch.
  EXPECT_FALSE(Drive(1, 1));
  sup_.OnGpioEvent(Gpio(hal::InputLine::kEstop, false));
  EXPECT_EQ(sup_.Cycle().state, SafetyState::kEstopLatched);
  EXPECT_TRUE(HasEvent(EventKind::kEstopReleased));
}

// Unreadable GPIO lines leave the e-stop unknown: the cart latches as for a press, in the same
// cycle, and stays latched (re-arm and enable refused) until the lines read again.
TEST_F(Supervisor, LostGpioLatchesLikeAnEstopUntilTheLinesReadAgain) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.OnGpioHealth(Status::Ok());
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.OnGpioHealth(Unavailable("sim:gpio: gone"));
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_TRUE(out.emergency_stop);
  EXPECT_EQ(out.command.left, 0);
  EXPECT_EQ(out.state, SafetyState::kEstopLatched);
  EXPECT_EQ(out.reason, StopReason::kGpioLost);
  EXPECT_TRUE(HasEvent(EventKind::kGpioLost));
  EXPECT_TRUE(sup_.snapshot().gpio_lost);
  sup_.OnGpioHealth(Unavailable("sim:gpio: gone"));  // still lost: one event, one count
  EXPECT_EQ(sup_.counters().gpio_losses, 1u);
  const Status r = sup_.Rearm();
  EXPECT_EQ(r.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.message().find("GPIO"), std::string::npos) << r.message();
  EXPECT_EQ(sup_.Enable(500).code(), StatusCode::kFailedPrecondition);
  sup_.OnGpioHealth(Status::Ok());
  EXPECT_TRUE(HasEvent(EventKind::kGpioRestored));
  EXPECT_EQ(sup_.Cycle().state, SafetyState::kEstopLatched);  // back, still latched
  ASSERT_TRUE(sup_.Rearm().ok());
  ASSERT_TRUE(sup_.Enable(500).ok());
}

TEST_F(Supervisor, ConsoleEstopLatches) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  sup_.ConsoleEstop("operator pressed STOP");
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_TRUE(out.emergency_stop);
  EXPECT_EQ(out.reason, StopReason::kEstopConsole);
  EXPECT_EQ(sup_.counters().estops, 1u);
}

TEST_F(Supervisor, RearmRefusedWhileEstopPressed) {
  Ready();
  sup_.OnGpioEvent(Gpio(hal::InputLine::kEstop, true));
  const Status st = sup_.Rearm();
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("still pressed"), std::string::npos);
  EXPECT_FALSE(sup_.Enable(500).ok());
  EXPECT_EQ(sup_.Cycle().state, SafetyState::kEstopLatched);
  EXPECT_TRUE(HasEvent(EventKind::kRearmRefused));
}

TEST_F(Supervisor, RearmThenFreshEnableIsNeededAfterEstop) {
  Ready();
  sup_.OnGpioEvent(Gpio(hal::InputLine::kEstop, true));
  sup_.OnGpioEvent(Gpio(hal::InputLine::kEstop, false));
  EXPECT_FALSE(sup_.Enable(500).ok());  // enable alone does not un-latch
  ASSERT_TRUE(sup_.Rearm().ok());
  EXPECT_EQ(sup_.Cycle().state, SafetyState::kDisarmed);
  EXPECT_FALSE(Drive(1, 1));  // re-armed is not enabled
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
  ASSERT_TRUE(sup_.Enable(500).ok());
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, RearmWithNothingLatchedIsRefused) {
  EXPECT_EQ(sup_.Rearm().code(), StatusCode::kFailedPrecondition);
}

TEST_F(Supervisor, FrontBumperStopsAndAllowsOnlyBackingAway) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.OnGpioEvent(Gpio(hal::InputLine::kBumperFront, true));
  CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_EQ(out.state, SafetyState::kStopped);
  EXPECT_EQ(out.reason, StopReason::kBumperFront);
  ASSERT_TRUE(Drive(1, 1));  // forward: refused by the bumper rule
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
  ASSERT_TRUE(Drive(0.5, -0.5));  // turning in place pushes one side forward: refused
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
  ASSERT_TRUE(Drive(-1, -0.5));  // backing away
  out = sup_.Cycle();
  EXPECT_TRUE(out.motion_allowed);
  EXPECT_EQ(out.command.left, -1);
}

TEST_F(Supervisor, RearBumperAllowsOnlyForward) {
  Ready();
  sup_.OnGpioEvent(Gpio(hal::InputLine::kBumperRear, true));
  ASSERT_TRUE(Drive(-1, -1));
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  // Both bumpers: nothing moves.
  sup_.OnGpioEvent(Gpio(hal::InputLine::kBumperFront, true));
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
  ASSERT_TRUE(Drive(-1, -1));
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, BumperReleaseRestoresNormalDriving) {
  Ready();
  sup_.OnGpioEvent(Gpio(hal::InputLine::kBumperFront, true));
  sup_.OnGpioEvent(Gpio(hal::InputLine::kBumperFront, false));
  EXPECT_TRUE(HasEvent(EventKind::kBumperReleased));
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, FailedDriveWriteStopsBothWheelsAndFaults) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.OnDriveWriteResult(IoError("modbus write to slave 1: Connection timed out"));
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_EQ(out.command.left, 0);
  EXPECT_EQ(out.command.right, 0);
  EXPECT_FALSE(out.drive_enabled);
  EXPECT_EQ(out.state, SafetyState::kFault);
  EXPECT_EQ(out.reason, StopReason::kDriveWriteFailed);
  EXPECT_EQ(sup_.counters().drive_write_failures, 1u);
}

TEST_F(Supervisor, RearmAfterFaultNeedsTheDriveCleared) {
  Ready();
  sup_.OnDriveWriteResult(IoError("timeout"));
  EXPECT_FALSE(sup_.Rearm().ok());
  sup_.OnDriveLatchedFault(Status::Ok());  // the daemon ran ClearFaults
  EXPECT_TRUE(HasEvent(EventKind::kDriveFaultCleared));
  ASSERT_TRUE(sup_.Rearm().ok());
  ASSERT_TRUE(sup_.Enable(500).ok());
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, DriveFaultBitsOrLatchedFaultFault) {
  Ready();
  hal::DriveFeedback fb;
  fb.bus_voltage = 24;
  fb.right_faults = 0x20;
  sup_.OnDriveFeedback(fb);
  EXPECT_EQ(sup_.Cycle().state, SafetyState::kFault);
  EXPECT_EQ(sup_.reason(), StopReason::kDriveFault);
  // The latched-fault poll faults the same way.
  SafetySupervisor other(clock_, Config());
  ASSERT_TRUE(other.Enable(500).ok());
  other.OnDriveLatchedFault(Unavailable("zlac8015d: no reply"));
  EXPECT_EQ(other.Cycle().state, SafetyState::kFault);
}

TEST_F(Supervisor, LowBatteryEndsTheRunAndRefusesNewOnes) {
  Run();
  hal::DriveFeedback fb;
  fb.bus_voltage = 24;
  sup_.OnDriveFeedback(fb);
  sup_.OnRunCommand({1, 1});
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  // A short dip is filtered out...
  fb.bus_voltage = 18;
  Step(10 * kMs);
  sup_.OnDriveFeedback(fb);
  EXPECT_FALSE(sup_.snapshot().battery_low);
  // ...a sustained one ends the run.
  for (int i = 0; i < 400 && !sup_.snapshot().battery_low; ++i) {
    Step(10 * kMs);
    sup_.OnDriveFeedback(fb);
    sup_.OnRunCommand({1, 1});
    sup_.OnConsoleHeartbeat();
  }
  const CycleOutput out = sup_.Cycle();
  EXPECT_TRUE(out.end_run);
  EXPECT_EQ(out.end_run_reason, StopReason::kLowBattery);
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_FALSE(sup_.run_active());
  EXPECT_FALSE(sup_.StartRun().ok());
  // Teleop stays allowed, to drive to the charger.
  ASSERT_TRUE(Drive(1, 1));
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  // Recovery needs the hysteresis margin.
  fb.bus_voltage = 22.5;
  for (int i = 0; i < 2000; ++i) {
    Step(10 * kMs);
    sup_.OnDriveFeedback(fb);
  }
  EXPECT_TRUE(sup_.snapshot().battery_low);
  fb.bus_voltage = 24;
  for (int i = 0; i < 2000; ++i) {
    Step(10 * kMs);
    sup_.OnDriveFeedback(fb);
  }
  EXPECT_FALSE(sup_.snapshot().battery_low);
  EXPECT_TRUE(HasEvent(EventKind::kBatteryRecovered));
}

TEST_F(Supervisor, StopRequestStopsAndEndsTheRun) {
  Run();
  sup_.OnRunCommand({1, 1});
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.RequestStop(EventSource::kOther, "disk space below the reserve");
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_TRUE(out.end_run);
  EXPECT_EQ(out.end_run_reason, StopReason::kStopRequest);
  EXPECT_EQ(out.state, SafetyState::kStopped);
  EXPECT_EQ(out.reason, StopReason::kStopRequest);
  bool named = false;
  for (const SafetyEvent& e : sup_.events())
    named |= e.kind == EventKind::kStopRequested && e.text.find("disk space") != std::string::npos;
  EXPECT_TRUE(named);
}

TEST_F(Supervisor, RunMovesWithoutOperatorDeadman) {
  Run();
  sup_.OnRunCommand({2, 2});
  const CycleOutput out = sup_.Cycle();
  EXPECT_TRUE(out.motion_allowed);
  EXPECT_EQ(out.command.left, 2);
  EXPECT_FALSE(Drive(1, 1));  // operator commands are refused during a run
}

TEST_F(Supervisor, RunRefusedWithoutConsoleLinkOrEnable) {
  EXPECT_FALSE(sup_.StartRun().ok());  // disarmed
  ASSERT_TRUE(sup_.Enable(500).ok());
  EXPECT_FALSE(sup_.StartRun().ok());  // no console link yet
  sup_.OnConsoleHeartbeat();
  Step(1000 * kMs);
  EXPECT_FALSE(sup_.StartRun().ok());  // link silent for 1 s
  sup_.OnConsoleHeartbeat();
  EXPECT_TRUE(sup_.StartRun().ok());
  EXPECT_TRUE(HasEvent(EventKind::kRunRefused));
}

TEST_F(Supervisor, RunEndsWhenConsoleLinkIsLost) {
  Run();
  const std::int64_t heartbeat = clock_.NowNs();
  for (int i = 0; i < 150; ++i) {
    Step();
    sup_.OnRunCommand({1, 1});
    const CycleOutput out = sup_.Cycle();
    EXPECT_EQ(out.motion_allowed, clock_.NowNs() - heartbeat < 1000 * kMs) << i;
  }
  EXPECT_FALSE(sup_.run_active());
  EXPECT_EQ(sup_.reason(), StopReason::kRunUnsupervised);
}

TEST_F(Supervisor, RunEndsWhenTheFollowerStops) {
  Run();
  sup_.OnRunCommand({1, 1});
  const std::int64_t t0 = clock_.NowNs();
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  clock_.AdvanceTo(t0 + 500 * kMs - 1);
  sup_.OnConsoleHeartbeat();
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  clock_.AdvanceTo(t0 + 500 * kMs);
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_TRUE(out.end_run);
  EXPECT_EQ(out.end_run_reason, StopReason::kRunCommandTimeout);
}

TEST_F(Supervisor, RunWithGamepadDeadmanRequiredEndsOnRelease) {
  SafetyConfig c = Config();
  c.run_requires_console_link = false;
  c.run_requires_gamepad_deadman = true;
  SafetySupervisor sup(clock_, c);
  ASSERT_TRUE(sup.Enable(500).ok());
  EXPECT_FALSE(sup.StartRun().ok());
  sup.OnGamepadDeadman(true);
  ASSERT_TRUE(sup.StartRun().ok());
  sup.OnRunCommand({1, 1});
  EXPECT_TRUE(sup.Cycle().motion_allowed);
  sup.OnGamepadDeadman(false);
  const CycleOutput out = sup.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_TRUE(out.end_run);
  EXPECT_EQ(out.end_run_reason, StopReason::kRunUnsupervised);
}

TEST_F(Supervisor, EstopDuringRunEndsIt) {
  Run();
  sup_.OnRunCommand({1, 1});
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.OnGpioEvent(Gpio(hal::InputLine::kEstop, true));
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_TRUE(out.end_run);
  EXPECT_TRUE(out.emergency_stop);
  EXPECT_EQ(out.end_run_reason, StopReason::kEstopGpio);
}

TEST_F(Supervisor, EndRunHoldsStill) {
  Run();
  sup_.OnRunCommand({1, 1});
  EXPECT_TRUE(sup_.Cycle().motion_allowed);
  sup_.EndRun();
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_FALSE(out.end_run);  // the daemon ended it; nothing to tell
  EXPECT_EQ(out.state, SafetyState::kEnabled);
  sup_.OnRunCommand({1, 1});  // refused: no run
  EXPECT_FALSE(sup_.Cycle().motion_allowed);
}

TEST_F(Supervisor, DisableStops) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  sup_.Disable();
  const CycleOutput out = sup_.Cycle();
  EXPECT_FALSE(out.motion_allowed);
  EXPECT_FALSE(out.drive_enabled);
  EXPECT_EQ(out.state, SafetyState::kDisarmed);
}

// --- events and configuration

TEST_F(Supervisor, EventRingIsBoundedAndPolledIncrementally) {
  SafetyConfig c = Config();
  c.event_capacity = 4;
  SafetySupervisor sup(clock_, c);
  for (int i = 0; i < 10; ++i) {
    sup.OnGpioEvent(Gpio(hal::InputLine::kBumperFront, i % 2 == 0));
  }
  const std::vector<SafetyEvent> all = sup.events();
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(all.front().id, 7u);
  EXPECT_EQ(all.back().id, 10u);
  EXPECT_EQ(sup.counters().events, 10u);
  EXPECT_EQ(sup.counters().events_dropped, 6u);
  const std::vector<SafetyEvent> since = sup.EventsSince(8);
  ASSERT_EQ(since.size(), 2u);
  EXPECT_EQ(since[0].id, 9u);
  EXPECT_EQ(since[0].source, EventSource::kGpio);
  EXPECT_EQ(since[0].stamp_ns, clock_.NowNs());
}

TEST_F(Supervisor, RefusedCommandEventsAreRateLimitedButCounted) {
  SafetySupervisor sup(clock_, SafetyConfig{});
  for (int i = 0; i < 50; ++i)
    EXPECT_FALSE(sup.OnOperatorCommand({1, {1, 1}, true, CommandSource::kConsole}));
  EXPECT_EQ(sup.counters().commands_refused, 50u);
  EXPECT_EQ(sup.events().size(), 1u);
}

TEST_F(Supervisor, SinkSeesEveryEvent) {
  std::vector<EventKind> seen;
  SafetySupervisor sup(clock_, Config(), [&](const SafetyEvent& e) { seen.push_back(e.kind); });
  ASSERT_TRUE(sup.Enable(500).ok());
  sup.ConsoleEstop("test");
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], EventKind::kEnabled);
  EXPECT_EQ(seen[1], EventKind::kEstop);
  // The logging sink formats without throwing.
  LoggingEventSink()(sup.events().back());
}

TEST(SafetyConfigTest, ValidateNamesTheField) {
  SafetyConfig c;
  EXPECT_TRUE(c.Validate().ok());
  c.deadman_timeout_ns = 0;
  EXPECT_NE(c.Validate().message().find("deadman_timeout_ns"), std::string::npos);
  c = {};
  c.event_capacity = 0;
  EXPECT_NE(c.Validate().message().find("event_capacity"), std::string::npos);
  ManualClock clock;
  EXPECT_FALSE(SafetySupervisor::Create(clock, c).ok());
  EXPECT_TRUE(SafetySupervisor::Create(clock, SafetyConfig{}).ok());
}

// --- latency in simulated time (the benchmark goals: e-stop edge to zero-speed write within
// 50 ms, deadman expiry to stop within 0.55 s of the last command), at a 100 Hz loop.

TEST_F(Supervisor, EstopEdgeToZeroWriteIsWithinOneCycle) {
  Ready();
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    ASSERT_TRUE(sup_.Rearm().ok() || sup_.state() == SafetyState::kEnabled);
    if (sup_.state() == SafetyState::kDisarmed) {
      ASSERT_TRUE(sup_.Enable(500).ok());
    }
    ASSERT_TRUE(Drive(1, 1));
    ASSERT_TRUE(sup_.Cycle().motion_allowed);
    // The edge lands anywhere inside the next cycle; the loop handles it at the cycle start.
    const std::int64_t edge = clock_.NowNs() + static_cast<std::int64_t>(rng() % kCycle);
    clock_.AdvanceTo(edge);
    sup_.OnGpioEvent({hal::InputLine::kEstop, true, edge});
    const std::int64_t next_cycle = edge + kCycle - (edge % kCycle);
    clock_.AdvanceTo(next_cycle);
    const CycleOutput out = sup_.Cycle();
    EXPECT_FALSE(out.motion_allowed);
    EXPECT_LE(clock_.NowNs() - edge, 50 * kMs);
    sup_.OnGpioEvent({hal::InputLine::kEstop, false, clock_.NowNs()});
  }
}

TEST_F(Supervisor, DeadmanStopIsWithinTimeoutPlusOneCycle) {
  Ready();
  ASSERT_TRUE(Drive(1, 1));
  const std::int64_t last = clock_.NowNs();
  std::int64_t stopped_at = -1;
  for (int i = 0; i < 100 && stopped_at < 0; ++i) {
    Step();
    if (!sup_.Cycle().motion_allowed) stopped_at = clock_.NowNs();
  }
  ASSERT_GE(stopped_at, 0);
  EXPECT_EQ(stopped_at - last, 500 * kMs);
  EXPECT_LE(stopped_at - last, 550 * kMs);
}

// --- property: while a stop condition is active, the output is zero.

TEST(SafetyProperty, RandomInputsNeverMoveWhileAStopConditionHolds) {
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    std::mt19937_64 rng(seed);
    ManualClock clock(0);
    SafetyConfig cfg;
    cfg.run_requires_gamepad_deadman = seed % 3 == 0;
    SafetySupervisor sup(clock, cfg);
    std::uint64_t seq = 0;
    // The model: the facts a test can know from the inputs alone.
    bool estop_line = false, front = false, rear = false, authority = false;
    bool latched = false, enabled = false;
    std::int64_t last_fresh = -1'000'000 * kMs;
    bool last_deadman = false;
    hal::WheelSpeeds last_wheels;
    for (int step = 0; step < 3000; ++step) {
      clock.AdvanceBy(static_cast<std::int64_t>(rng() % (30 * kMs)));
      const int what = static_cast<int>(rng() % 20);
      const bool on = rng() % 2 == 0;
      switch (what) {
        case 0:
          sup.OnGpioEvent({hal::InputLine::kEstop, on, clock.NowNs()});
          if (on && !estop_line) {
            latched = true;
            enabled = false;
          }
          estop_line = on;
          break;
        case 1:
          sup.OnGpioEvent({hal::InputLine::kBumperFront, on, clock.NowNs()});
          front = on;
          break;
        case 2:
          sup.OnGpioEvent({hal::InputLine::kBumperRear, on, clock.NowNs()});
          rear = on;
          break;
        case 3:
          if (sup.Rearm().ok()) latched = false;
          break;
        case 4:
          if (sup.Enable(static_cast<int>(rng() % 700)).ok()) enabled = true;
          break;
        case 5:
          if (rng() % 4 == 0) {
            sup.Disable();
            enabled = false;
          }
          break;
        case 6:
          authority = on || rng() % 4 != 0;
          sup.SetControlAuthority(authority);
          break;
        case 7:
          if (rng() % 10 == 0) {
            sup.ConsoleEstop("random");
            latched = true;
            enabled = false;
          }
          break;
        case 8:
          if (rng() % 10 == 0) {
            sup.OnDriveWriteResult(IoError("random"));
            latched = true;
            enabled = false;
          }
          break;
        case 9: sup.OnDriveLatchedFault(Status::Ok()); break;
        case 10: sup.OnConsoleHeartbeat(); break;
        case 11: (void)sup.StartRun(); break;
        case 12:
          sup.OnRunCommand(
              {static_cast<double>(rng() % 5) - 2, static_cast<double>(rng() % 5) - 2});
          break;
        case 13:
          if (rng() % 8 == 0) sup.RequestStop(EventSource::kOther, "random");
          break;
        case 14: sup.OnGamepadDeadman(on); break;
        default: {
          // Mostly fresh commands, sometimes stale ones.
          const std::uint64_t s = rng() % 8 == 0 ? seq : ++seq;
          OperatorCommand c{
              s,
              {static_cast<double>(rng() % 5) - 2, static_cast<double>(rng() % 5) - 2},
              rng() % 5 != 0,
              CommandSource::kConsole};
          if (sup.OnOperatorCommand(c)) {
            last_fresh = clock.NowNs();
            last_deadman = c.deadman;
            last_wheels = c.wheels;
          }
        }
      }
      const CycleOutput out = sup.Cycle();
      const bool moving = out.motion_allowed || out.command.left != 0 || out.command.right != 0;
      if (!moving) continue;
      // Motion needs: no e-stop (line or latch), no fault latch, enabled, bumper rule.
      ASSERT_FALSE(estop_line) << "seed " << seed << " step " << step;
      ASSERT_FALSE(latched) << "seed " << seed << " step " << step;
      ASSERT_TRUE(enabled) << "seed " << seed << " step " << step;
      ASSERT_FALSE(front && rear) << "seed " << seed << " step " << step;
      if (front) {
        ASSERT_TRUE(out.command.left <= 0 && out.command.right <= 0);
      }
      if (rear) {
        ASSERT_TRUE(out.command.left >= 0 && out.command.right >= 0);
      }
      if (!sup.run_active()) {
        // Teleop: authority, a fresh command within 0.5 s, deadman held, that very command.
        ASSERT_TRUE(authority) << "seed " << seed << " step " << step;
        ASSERT_LT(clock.NowNs() - last_fresh, 500 * kMs) << "seed " << seed << " step " << step;
        ASSERT_TRUE(last_deadman);
        ASSERT_EQ(out.command.left, last_wheels.left);
        ASSERT_EQ(out.command.right, last_wheels.right);
      }
    }
  }
}

}  // namespace
}  // namespace soi::cart::safety
