// The cart's `sim` GPIO and gamepad backends against soi-sim as a child process: injected
// faults arrive as GpioEvents, outputs the cart writes show in the simulator, the gamepad a
// test sets is what the cart polls, and a simulator that goes away is an error, not a crash.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "sim_process.hpp"
#include "soi/cart/backends/sim/sim_gamepad_client.hpp"
#include "soi/cart/backends/sim/sim_gpio_client.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::sim {
namespace {

namespace pb = ::soi::v1::sim;
using hal::GamepadButton;
using hal::GpioEvent;
using hal::InputLine;
using hal::OutputLine;
using hil::SimProcess;
using hil::TempPath;
constexpr std::int64_t kMs = 1'000'000;

class SimCartDevicesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(sim.WaitReady());
    auto c = SimClient::Connect(sock, "sim_cart_devices_test");
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    test = std::move(c).value();
    ASSERT_TRUE(test->hello().lockstep);
    // The cart's clock follows simulator time in lockstep.
    ASSERT_TRUE(test->StepTo(250 * kMs).ok());
    clock.AdvanceTo(250 * kMs);
  }

  // One WaitEvents call: everything that arrived within `timeout_ms`.
  std::vector<GpioEvent> WaitOnce(SimGpioClient& gpio, int timeout_ms) {
    std::vector<GpioEvent> events;
    const Status s = gpio.WaitEvents(timeout_ms * kMs, &events);
    EXPECT_TRUE(s.ok()) << s.ToString();
    return events;
  }

  const std::string sock = TempPath("soi-sim-ctl");
  SimProcess sim{{"--scene", "gallery", "--lockstep", "--control", sock}};
  std::unique_ptr<SimClient> test;
  ManualClock clock;
};

TEST_F(SimCartDevicesTest, EstopAndBumperFaultsArriveAsEventsWithinOnePoll) {
  SimGpioClient gpio({sock, 2000}, clock);
  ASSERT_TRUE(gpio.Configure().ok());
  EXPECT_EQ(gpio.time_map().offset_ns(), 0);  // lockstep: simulator time is the cart's
  ASSERT_TRUE(gpio.Activate().ok());

  // First the e-stop's level at Activate.
  std::vector<GpioEvent> ev = WaitOnce(gpio, 0);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].line, InputLine::kEstop);
  EXPECT_FALSE(ev[0].active);
  EXPECT_EQ(ev[0].stamp_ns, 250 * kMs);

  ASSERT_TRUE(test->InjectFault("failure estop press").ok());
  ev = WaitOnce(gpio, 1000);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].line, InputLine::kEstop);
  EXPECT_TRUE(ev[0].active);
  EXPECT_EQ(ev[0].stamp_ns, 250 * kMs);
  EXPECT_TRUE(gpio.ReadInput(InputLine::kEstop).value());

  // A scheduled fault is stamped with the simulator time it happened at.
  ASSERT_TRUE(test->InjectFault("failure bumper front hit at 0.4").ok());
  EXPECT_TRUE(WaitOnce(gpio, 20).empty());  // not yet: time has not moved
  ASSERT_TRUE(test->StepTo(500 * kMs).ok());
  ev = WaitOnce(gpio, 1000);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].line, InputLine::kBumperFront);
  EXPECT_TRUE(ev[0].active);
  EXPECT_EQ(ev[0].stamp_ns, 400 * kMs);
  EXPECT_TRUE(gpio.ReadInput(InputLine::kBumperFront).value());
  EXPECT_FALSE(gpio.ReadInput(InputLine::kBumperRear).value());

  ASSERT_TRUE(test->InjectFault("failure bumper rear hit").ok());
  ASSERT_TRUE(test->InjectFault("failure estop release").ok());
  ev = WaitOnce(gpio, 1000);
  // Both may come in one poll or the second in the next.
  if (ev.size() == 1) {
    const std::vector<GpioEvent> more = WaitOnce(gpio, 1000);
    ev.insert(ev.end(), more.begin(), more.end());
  }
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].line, InputLine::kBumperRear);
  EXPECT_TRUE(ev[0].active);
  EXPECT_EQ(ev[1].line, InputLine::kEstop);
  EXPECT_FALSE(ev[1].active);

  // Nothing else pending: a poll times out empty.
  EXPECT_TRUE(WaitOnce(gpio, 30).empty());
  ASSERT_TRUE(gpio.Deactivate().ok());
  ASSERT_TRUE(gpio.Cleanup().ok());
}

TEST_F(SimCartDevicesTest, ActivateWithTheEstopHeldReportsItPressed) {
  ASSERT_TRUE(test->InjectFault("failure estop press").ok());
  SimGpioClient gpio({sock, 2000}, clock);
  ASSERT_TRUE(gpio.Configure().ok());
  ASSERT_TRUE(gpio.Activate().ok());
  std::vector<GpioEvent> ev = WaitOnce(gpio, 0);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].line, InputLine::kEstop);
  EXPECT_TRUE(ev[0].active);
  // The press from before Activate is not reported a second time.
  EXPECT_TRUE(WaitOnce(gpio, 30).empty());
}

TEST_F(SimCartDevicesTest, OutputsWrittenByTheCartShowInTheSimulator) {
  SimGpioClient gpio({sock, 2000}, clock);
  ASSERT_TRUE(gpio.Configure().ok());
  ASSERT_TRUE(gpio.Activate().ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kBeeper, true).ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kFiducialLights, true).ok());
  auto g = test->GetGpio();
  ASSERT_TRUE(g.ok());
  ASSERT_EQ(g->outputs_size(), 3);
  EXPECT_FALSE(g->outputs(0));
  EXPECT_TRUE(g->outputs(1));
  EXPECT_TRUE(g->outputs(2));
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kBeeper, false).ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kBeeper, true).ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kStatusLed, true).ok());
  g = test->GetGpio();
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->output_rises(1), 2);  // two beeps
  EXPECT_TRUE(g->outputs(0));
  // Deactivate is the safe state: every output off.
  ASSERT_TRUE(gpio.Deactivate().ok());
  g = test->GetGpio();
  ASSERT_TRUE(g.ok());
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(g->outputs(i)) << i;
  EXPECT_EQ(gpio.WriteOutput(OutputLine::kBeeper, true).code(), StatusCode::kFailedPrecondition);
}

TEST_F(SimCartDevicesTest, GamepadSetByTheTestIsPolledWithTheDeadman) {
  SimGamepadClient pad({sock, 2000}, clock);
  ASSERT_TRUE(pad.Configure().ok());
  ASSERT_TRUE(pad.Activate().ok());
  hal::GamepadState s;
  ASSERT_TRUE(pad.Poll(&s).ok());
  EXPECT_FALSE(s.deadman);

  pb::SetGamepad set;
  set.set_connected(true);
  for (double a : {0.5, -0.25, 0.0, 1.0}) set.add_axes(a);
  set.set_buttons(static_cast<std::uint32_t>(GamepadButton::kA) |
                  static_cast<std::uint32_t>(GamepadButton::kRightShoulder));
  set.set_deadman(true);
  ASSERT_TRUE(test->StepTo(300 * kMs).ok());
  ASSERT_TRUE(test->SetGamepad(set).ok());
  ASSERT_TRUE(pad.Poll(&s).ok());
  EXPECT_TRUE(s.connected);
  EXPECT_TRUE(s.deadman);
  EXPECT_EQ(s.axes[0], 0.5);
  EXPECT_EQ(s.axes[1], -0.25);
  EXPECT_EQ(s.axes[3], 1.0);
  EXPECT_EQ(s.buttons, set.buttons());
  EXPECT_EQ(s.stamp_ns, 300 * kMs);

  // Deadman let go.
  set.set_deadman(false);
  ASSERT_TRUE(test->SetGamepad(set).ok());
  ASSERT_TRUE(pad.Poll(&s).ok());
  EXPECT_FALSE(s.deadman);

  // Unplugged: connected = false, not an error, and no deadman whatever was set.
  set.set_connected(false);
  set.set_deadman(true);
  ASSERT_TRUE(test->SetGamepad(set).ok());
  const Status p = pad.Poll(&s);
  EXPECT_TRUE(p.ok()) << p.ToString();
  EXPECT_FALSE(s.connected);
  EXPECT_FALSE(s.deadman);
}

TEST_F(SimCartDevicesTest, SimulatorGoneIsUnavailableNotACrash) {
  SimGpioClient gpio({sock, 500}, clock);
  SimGamepadClient pad({sock, 500}, clock);
  ASSERT_TRUE(gpio.Configure().ok());
  ASSERT_TRUE(gpio.Activate().ok());
  ASSERT_TRUE(pad.Configure().ok());
  ASSERT_TRUE(pad.Activate().ok());
  kill(sim.pid(), SIGKILL);
  sim.Wait();
  std::vector<GpioEvent> ev;
  Status s = gpio.WaitEvents(200 * kMs, &ev);
  for (int i = 0; i < 5 && s.ok(); ++i) s = gpio.WaitEvents(200 * kMs, &ev);
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.ToString();
  hal::GamepadState st;
  s = pad.Poll(&st);
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.ToString();
  EXPECT_NE(s.message().find("sim:gamepad@" + sock), std::string::npos) << s.message();
}

TEST(SimCartDevices, OptionsSection) {
  auto doc = config::Document::LoadString(
      "gpio: {type: sim, socket: /run/soi-sim.sock, reply_timeout_ms: 750}\n"
      "gamepad: {type: sim, sockt: /tmp/x}\n",
      "cart.yaml");
  ASSERT_TRUE(doc.ok());
  const SimDeviceOptions o = ParseSimDeviceOptions(doc->root()["gpio"]);
  EXPECT_TRUE(doc->ok());
  EXPECT_EQ(o.socket, "/run/soi-sim.sock");
  EXPECT_EQ(o.reply_timeout_ms, 750);
  ParseSimDeviceOptions(doc->root()["gamepad"]);
  ASSERT_FALSE(doc->ok());
  const std::string m = doc->status().message();
  EXPECT_NE(m.find("did you mean 'socket'"), std::string::npos) << m;
  EXPECT_NE(m.find("gamepad.socket"), std::string::npos) << m;  // required
}

TEST(SimCartDevices, NoSimulatorNamesTheSocket) {
  ManualClock clock;
  const std::string sock = TempPath("soi-sim-none");
  SimGpioClient gpio({sock, 500}, clock);
  const Status s = gpio.Configure();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.ToString();
  EXPECT_NE(s.message().find(sock), std::string::npos) << s.message();
  SimGamepadClient pad({sock, 500}, clock);
  EXPECT_EQ(pad.Configure().code(), StatusCode::kUnavailable);
}

TEST(SimCartDevices, RealTimeStampsAreCarriedToTheCartClock) {
  const std::string sock = TempPath("soi-sim-ctl");
  SimProcess sim({"--scene", "gallery", "--control", sock});
  ASSERT_TRUE(sim.WaitReady());
  Clock& clock = SteadyClock::Instance();
  SimGpioClient gpio({sock, 2000}, clock);
  ASSERT_TRUE(gpio.Configure().ok());
  ASSERT_TRUE(gpio.Activate().ok());
  // Simulator time starts at its own start; the cart's clock does not.
  EXPECT_NE(gpio.time_map().offset_ns(), 0);
  auto test = SimClient::Connect(sock, "sim_cart_devices_test");
  ASSERT_TRUE(test.ok());
  std::vector<GpioEvent> ev;
  ASSERT_TRUE(gpio.WaitEvents(0, &ev).ok());  // the initial e-stop level
  ev.clear();
  const std::int64_t before = clock.NowNs();
  ASSERT_TRUE((*test)->InjectFault("failure estop press").ok());
  const std::int64_t after = clock.NowNs();
  ASSERT_TRUE(gpio.WaitEvents(1000 * kMs, &ev).ok());
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_TRUE(ev[0].active);
  // Stamped between the request and its reply, within the offset's error (half a round trip)
  // plus the simulator's physics tick.
  EXPECT_GE(ev[0].stamp_ns, before - 20 * kMs);
  EXPECT_LE(ev[0].stamp_ns, after + 20 * kMs);

  SimGamepadClient pad({sock, 2000}, clock);
  ASSERT_TRUE(pad.Configure().ok());
  ASSERT_TRUE(pad.Activate().ok());
  pb::SetGamepad set;
  set.set_connected(true);
  set.set_deadman(true);
  const std::int64_t set_at = clock.NowNs();
  ASSERT_TRUE((*test)->SetGamepad(set).ok());
  hal::GamepadState s;
  ASSERT_TRUE(pad.Poll(&s).ok());
  EXPECT_TRUE(s.deadman);
  EXPECT_NEAR(static_cast<double>(s.stamp_ns), static_cast<double>(set_at), 20.0 * kMs);
}

}  // namespace
}  // namespace soi::sim
