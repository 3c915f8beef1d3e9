// Simulated GPIO and gamepad through the cart's HAL interfaces, on a lockstep clock.
#include "soi/hw_sim/sim_devices.hpp"

#include <gtest/gtest.h>

namespace soi::sim {
namespace {

using hal::GpioEvent;
using hal::InputLine;
using hal::OutputLine;

TEST(SimGpio, EstopEventCarriesSimulatorTime) {
  ManualClock clock(1000);
  auto bank = std::make_shared<SimGpioBank>(clock);
  SimGpioLines gpio(bank);
  ASSERT_TRUE(gpio.Configure().ok());
  ASSERT_TRUE(gpio.Activate().ok());
  clock.AdvanceTo(5'000'000);
  bank->SetInput(InputLine::kEstop, true);
  bank->SetInput(InputLine::kEstop, true);  // no change, no event
  clock.AdvanceTo(6'000'000);
  bank->SetInput(InputLine::kBumperFront, true);
  std::vector<GpioEvent> events;
  ASSERT_TRUE(gpio.WaitEvents(0, &events).ok());
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].line, InputLine::kEstop);
  EXPECT_TRUE(events[0].active);
  EXPECT_EQ(events[0].stamp_ns, 5'000'000);
  EXPECT_EQ(events[1].line, InputLine::kBumperFront);
  EXPECT_EQ(events[1].stamp_ns, 6'000'000);
  EXPECT_TRUE(gpio.ReadInput(InputLine::kEstop).value());
  EXPECT_FALSE(gpio.ReadInput(InputLine::kBumperRear).value());
}

TEST(SimGpio, OutputsAreVisibleToTheSimulatorAndOffAfterDeactivate) {
  ManualClock clock;
  auto bank = std::make_shared<SimGpioBank>(clock);
  SimGpioLines gpio(bank);
  ASSERT_TRUE(gpio.Configure().ok());
  ASSERT_TRUE(gpio.Activate().ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kBeeper, true).ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kBeeper, false).ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kBeeper, true).ok());
  ASSERT_TRUE(gpio.WriteOutput(OutputLine::kFiducialLights, true).ok());
  EXPECT_EQ(bank->output_rises(OutputLine::kBeeper), 2);
  EXPECT_TRUE(bank->output(OutputLine::kFiducialLights));
  ASSERT_TRUE(gpio.Deactivate().ok());
  EXPECT_FALSE(bank->output(OutputLine::kFiducialLights));
  EXPECT_FALSE(bank->output(OutputLine::kBeeper));
  // An inactive device refuses cyclic calls.
  EXPECT_EQ(gpio.WriteOutput(OutputLine::kBeeper, true).code(), StatusCode::kFailedPrecondition);
}

TEST(SimGpio, EachSubscriberGetsEveryEvent) {
  ManualClock clock;
  auto bank = std::make_shared<SimGpioBank>(clock);
  SimGpioLines a(bank), b(bank);
  for (auto* g : {&a, &b}) {
    ASSERT_TRUE(g->Configure().ok());
    ASSERT_TRUE(g->Activate().ok());
  }
  bank->SetInput(InputLine::kBumperRear, true);
  std::vector<GpioEvent> ea, eb;
  ASSERT_TRUE(a.WaitEvents(0, &ea).ok());
  ASSERT_TRUE(b.WaitEvents(0, &eb).ok());
  EXPECT_EQ(ea.size(), 1u);
  EXPECT_EQ(eb.size(), 1u);
}

TEST(SimGpio, UnsubscribedQueueStopsCollecting) {
  ManualClock clock;
  SimGpioBank bank(clock);
  const int a = bank.Subscribe(), b = bank.Subscribe();
  bank.Unsubscribe(a);
  bank.SetInput(InputLine::kEstop, true);
  EXPECT_TRUE(bank.TakeEvents(a, 0).empty());
  EXPECT_EQ(bank.TakeEvents(b, 0).size(), 1u);
  EXPECT_TRUE(bank.TakeEvents(99, 0).empty());  // an unknown id is not an error
}

TEST(SimGamepad, DisconnectedPadIsNeutral) {
  ManualClock clock;
  auto pad = std::make_shared<SimGamepadState>(clock);
  SimGamepad gp(pad);
  ASSERT_TRUE(gp.Configure().ok());
  ASSERT_TRUE(gp.Activate().ok());
  pad->SetConnected(true);
  pad->SetAxes({0.5, 2.0, 0, -3.0});
  pad->SetDeadman(true);
  hal::GamepadState s;
  ASSERT_TRUE(gp.Poll(&s).ok());
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.axes[1], 1.0);  // clamped
  EXPECT_EQ(s.axes[3], -1.0);
  EXPECT_TRUE(s.deadman);
  pad->SetConnected(false);
  ASSERT_TRUE(gp.Poll(&s).ok());
  EXPECT_FALSE(s.connected);
  EXPECT_FALSE(s.deadman);
  EXPECT_EQ(s.axes[0], 0.0);
}

}  // namespace
}  // namespace soi::sim
