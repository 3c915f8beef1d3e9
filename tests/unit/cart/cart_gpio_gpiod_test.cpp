// The libgpiod backend without GPIO hardware: these machines have no /dev/gpiochip* and cannot
// load gpio-sim or gpio-mockup, so only the paths that need no chip are tested here (a missing
// chip is named with what exists; the lifecycle refuses cyclic calls before Activate).
#include <gtest/gtest.h>

#include "soi/cart/gpio/gpiod_lines.hpp"

namespace soi::cart::gpio {
namespace {

GpiodOptions Options(const std::string& chip) {
  GpiodOptions o;
  o.chip = chip;
  o.inputs[0].configured = true;
  o.inputs[0].offset = 17;
  return o;
}

TEST(GpiodLines, AvailableInThisBuild) {
  EXPECT_TRUE(GpiodAvailable());
}

TEST(GpiodLines, MissingChipIsNamedWithWhatExists) {
  ManualClock clock;
  auto lines = CreateGpiodLines(Options("gpiochip-nonexistent"), clock);
  ASSERT_TRUE(lines.ok()) << lines.status().ToString();
  EXPECT_EQ((*lines)->name(), "gpiod:gpiochip-nonexistent");
  const Status s = (*lines)->Configure();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
  EXPECT_NE(s.message().find("cannot open chip 'gpiochip-nonexistent'"), std::string::npos)
      << s.message();
  // Either the chips this machine has, or that it has none.
  const bool lists = s.message().find("chips here: gpiochip") != std::string::npos ||
                     s.message().find("no GPIO chips on this machine") != std::string::npos;
  EXPECT_TRUE(lists) << s.message();
  EXPECT_EQ((*lines)->state(), hal::DeviceState::kError);
  EXPECT_TRUE((*lines)->Cleanup().ok());
}

TEST(GpiodLines, CyclicCallsNeedActive) {
  ManualClock clock;
  auto lines = CreateGpiodLines(Options("gpiochip0"), clock);
  ASSERT_TRUE(lines.ok());
  EXPECT_EQ((*lines)->ReadInput(hal::InputLine::kEstop).status().code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ((*lines)->WriteOutput(hal::OutputLine::kBeeper, true).code(),
            StatusCode::kFailedPrecondition);
  std::vector<hal::GpioEvent> events;
  EXPECT_EQ((*lines)->WaitEvents(0, &events).code(), StatusCode::kFailedPrecondition);
}

TEST(GpiodLines, InvalidOptionsAreRefusedAtCreation) {
  ManualClock clock;
  GpiodOptions o;  // no e-stop
  auto lines = CreateGpiodLines(o, clock);
  ASSERT_FALSE(lines.ok());
  EXPECT_EQ(lines.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace soi::cart::gpio
