// The gpiod backend's options: the YAML section, its errors, and Validate.
#include <gtest/gtest.h>

#include "soi/cart/gpio/gpiod_lines.hpp"
#include "yaml_test_util.hpp"

namespace soi::cart::gpio {
namespace {

using hal::InputLine;
using hal::OutputLine;

using Parsed = test::ParsedSection<GpiodOptions>;

Parsed Parse(const std::string& yaml) {
  return test::ParseSection(yaml, "gpio", ParseGpiodOptions);
}

TEST(GpiodOptions, FullSection) {
  const Parsed p = Parse(R"(
gpio:
  type: gpiod
  chip: pinctrl-bcm2711
  consumer: cartd-test
  debounce_ms: 25
  estop: {line: 17, active_low: true, bias: pull-up}
  bumper_front: {line: BUMPER_F, active_low: true}
  bumper_rear: {line: 23, bias: pull-down}
  status_led: {line: 5}
  beeper: {line: BEEP, default: false}
  fiducial_lights: {line: 13, active_low: true, default: true}
)");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  const GpiodOptions& o = p.options;
  EXPECT_EQ(o.chip, "pinctrl-bcm2711");
  EXPECT_EQ(o.consumer, "cartd-test");
  EXPECT_EQ(o.debounce_ms, 25);
  const LineOptions& estop = o.inputs[static_cast<int>(InputLine::kEstop)];
  EXPECT_TRUE(estop.configured);
  EXPECT_EQ(estop.offset, 17);
  EXPECT_TRUE(estop.active_low);
  EXPECT_EQ(estop.bias, Bias::kPullUp);
  const LineOptions& front = o.inputs[static_cast<int>(InputLine::kBumperFront)];
  EXPECT_EQ(front.offset, -1);
  EXPECT_EQ(front.name, "BUMPER_F");
  EXPECT_EQ(front.Describe(), "'BUMPER_F'");
  EXPECT_EQ(o.inputs[static_cast<int>(InputLine::kBumperRear)].bias, Bias::kPullDown);
  EXPECT_EQ(o.outputs[static_cast<int>(OutputLine::kBeeper)].name, "BEEP");
  const LineOptions& lights = o.outputs[static_cast<int>(OutputLine::kFiducialLights)];
  EXPECT_TRUE(lights.active_low);
  EXPECT_TRUE(lights.default_value);
  EXPECT_FALSE(o.outputs[static_cast<int>(OutputLine::kStatusLed)].default_value);
  EXPECT_TRUE(o.Validate().ok()) << o.Validate().ToString();
}

TEST(GpiodOptions, MinimalSectionHasDefaultsAndOnlyTheEstop) {
  const Parsed p = Parse("gpio: {type: gpiod, estop: {line: 4}}\n");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  EXPECT_EQ(p.options.chip, "gpiochip0");
  EXPECT_EQ(p.options.debounce_ms, 10);
  EXPECT_FALSE(p.options.inputs[1].configured);
  EXPECT_FALSE(p.options.outputs[0].configured);
  EXPECT_TRUE(p.options.Validate().ok());
}

TEST(GpiodOptions, UnknownKeySuggestsTheNearest) {
  const Parsed p = Parse("gpio: {type: gpiod, debounce_sm: 5, estop: {line: 4}}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("unknown key 'debounce_sm'"), std::string::npos)
      << p.status.message();
  EXPECT_NE(p.status.message().find("did you mean 'debounce_ms'"), std::string::npos);
  EXPECT_NE(p.status.message().find("cart.yaml:1:"), std::string::npos);
}

TEST(GpiodOptions, UnknownLineKeyAndBadBiasAreNamed) {
  const Parsed p = Parse(R"(
gpio:
  estop: {line: 4, activ_low: true}
  bumper_front: {line: 5, bias: pullup}
)");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("did you mean 'active_low'"), std::string::npos)
      << p.status.message();
  EXPECT_NE(p.status.message().find("gpio.bumper_front.bias"), std::string::npos)
      << p.status.message();
  EXPECT_NE(p.status.message().find("pull-up"), std::string::npos);
}

TEST(GpiodOptions, MissingEstopAndLineAreErrors) {
  const Parsed a = Parse("gpio: {type: gpiod, beeper: {line: 3}}\n");
  ASSERT_FALSE(a.status.ok());
  EXPECT_NE(a.status.message().find("estop"), std::string::npos) << a.status.message();
  const Parsed b = Parse("gpio: {estop: {active_low: true}}\n");
  ASSERT_FALSE(b.status.ok());
  EXPECT_NE(b.status.message().find("gpio.estop"), std::string::npos) << b.status.message();
  EXPECT_NE(b.status.message().find("line"), std::string::npos);
}

TEST(GpiodOptions, WrongTypeAndBadValuesAreErrors) {
  EXPECT_FALSE(Parse("gpio: {type: sim, estop: {line: 4}}\n").status.ok());
  EXPECT_FALSE(Parse("gpio: {estop: {line: 4}, debounce_ms: -1}\n").status.ok());
  EXPECT_FALSE(Parse("gpio: {estop: {line: [4]}}\n").status.ok());
  EXPECT_FALSE(Parse("gpio: {estop: {line: 4, active_low: maybe}}\n").status.ok());
  EXPECT_FALSE(Parse("gpio: [estop]\n").status.ok());
}

TEST(GpiodOptions, ValidateRefusesALineUsedTwice) {
  GpiodOptions o;
  o.inputs[0] = {true, 17, "", false, Bias::kAsIs, false};
  o.outputs[1] = {true, 17, "", false, Bias::kAsIs, false};
  const Status s = o.Validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("gpio.beeper.line: 17 is already gpio.estop"), std::string::npos)
      << s.message();
  o.outputs[1] = {true, -1, "X", false, Bias::kAsIs, false};
  o.inputs[2] = {true, -1, "X", false, Bias::kAsIs, false};
  EXPECT_FALSE(o.Validate().ok());
}

TEST(GpiodOptions, ValidateNeedsTheEstop) {
  GpiodOptions o;
  const Status s = o.Validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("gpio.estop"), std::string::npos);
}

}  // namespace
}  // namespace soi::cart::gpio

#ifdef SOI_NO_GPIOD
namespace soi::cart::gpio {
namespace {
TEST(GpiodLines, UnsupportedWithoutLibgpiod) {
  ManualClock clock;
  GpiodOptions o;
  o.inputs[0].configured = true;
  o.inputs[0].offset = 17;
  EXPECT_FALSE(GpiodAvailable());
  const auto lines = CreateGpiodLines(o, clock);
  EXPECT_EQ(lines.status().code(), StatusCode::kUnsupported);
  EXPECT_NE(lines.status().message().find("SOI_WITH_GPIOD"), std::string::npos);
}
}  // namespace
}  // namespace soi::cart::gpio
#endif
