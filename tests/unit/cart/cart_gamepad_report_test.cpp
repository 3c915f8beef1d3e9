// The Xbox 360 wired pad's 20-byte input report: every button bit, axis extremes, the radial
// dead zone, the deadman, and refused messages.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "soi/cart/gamepad/xbox360_report.hpp"

namespace soi::cart::gamepad {
namespace {

using hal::GamepadButton;

struct Sticks {
  std::int16_t lx = 0, ly = 0, rx = 0, ry = 0;
};

// The bytes a pad sends: type 0x00, length 0x14, buttons, triggers, sticks, six zero bytes.
std::vector<std::uint8_t> Report(std::uint16_t buttons, std::uint8_t lt = 0, std::uint8_t rt = 0,
                                 Sticks s = {}) {
  std::vector<std::uint8_t> b(20, 0);
  b[1] = 0x14;
  b[2] = static_cast<std::uint8_t>(buttons & 0xff);
  b[3] = static_cast<std::uint8_t>(buttons >> 8);
  b[4] = lt;
  b[5] = rt;
  const std::array<std::int16_t, 4> axes = {s.lx, s.ly, s.rx, s.ry};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto u = static_cast<std::uint16_t>(axes[i]);
    b[6 + 2 * i] = static_cast<std::uint8_t>(u & 0xff);
    b[7 + 2 * i] = static_cast<std::uint8_t>(u >> 8);
  }
  return b;
}

Xbox360Report Parse(const std::vector<std::uint8_t>& b) {
  auto r = ParseXbox360Report(b);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : Xbox360Report{};
}

TEST(Xbox360Report, NeutralPad) {
  const Xbox360Report r = Parse(Report(0));
  EXPECT_EQ(r.buttons, 0);
  EXPECT_EQ(r.left_trigger, 0);
  const hal::GamepadState s = ToGamepadState(r, {}, 42);
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.stamp_ns, 42);
  for (double a : s.axes) EXPECT_EQ(a, 0.0);
  EXPECT_EQ(s.buttons, 0u);
  EXPECT_FALSE(s.deadman);
}

TEST(Xbox360Report, CapturedBytesWithAHeldAndLeftStickUp) {
  // 00 14 00 10 00 00 00 00 ff 7f 00 00 00 00 00 00 00 00 00 00: A, left stick full up.
  const std::vector<std::uint8_t> bytes = {0x00, 0x14, 0x00, 0x10, 0x00, 0x00, 0x00,
                                           0x00, 0xff, 0x7f, 0x00, 0x00, 0x00, 0x00,
                                           0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  const Xbox360Report r = Parse(bytes);
  EXPECT_TRUE(r.pressed(Xbox360Button::kA));
  EXPECT_EQ(r.left_y, 32767);
  const hal::GamepadState s = ToGamepadState(r, {}, 0);
  EXPECT_EQ(s.buttons, static_cast<std::uint32_t>(GamepadButton::kA));
  EXPECT_DOUBLE_EQ(s.axes[1], 1.0);  // y up is positive
  EXPECT_EQ(s.axes[0], 0.0);
}

struct ButtonCase {
  Xbox360Button pad;
  int byte;  // 2 or 3
  std::uint8_t mask;
  std::uint32_t hal;  // 0: not a HAL button
};

TEST(Xbox360Report, EveryButtonBit) {
  const std::vector<ButtonCase> cases = {
      {Xbox360Button::kDpadUp, 2, 0x01, 0},
      {Xbox360Button::kDpadDown, 2, 0x02, 0},
      {Xbox360Button::kDpadLeft, 2, 0x04, 0},
      {Xbox360Button::kDpadRight, 2, 0x08, 0},
      {Xbox360Button::kStart, 2, 0x10, static_cast<std::uint32_t>(GamepadButton::kStart)},
      {Xbox360Button::kBack, 2, 0x20, static_cast<std::uint32_t>(GamepadButton::kBack)},
      {Xbox360Button::kLeftStick, 2, 0x40, 0},
      {Xbox360Button::kRightStick, 2, 0x80, 0},
      {Xbox360Button::kLeftShoulder, 3, 0x01,
       static_cast<std::uint32_t>(GamepadButton::kLeftShoulder)},
      {Xbox360Button::kRightShoulder, 3, 0x02,
       static_cast<std::uint32_t>(GamepadButton::kRightShoulder)},
      {Xbox360Button::kGuide, 3, 0x04, 0},
      {Xbox360Button::kA, 3, 0x10, static_cast<std::uint32_t>(GamepadButton::kA)},
      {Xbox360Button::kB, 3, 0x20, static_cast<std::uint32_t>(GamepadButton::kB)},
      {Xbox360Button::kX, 3, 0x40, static_cast<std::uint32_t>(GamepadButton::kX)},
      {Xbox360Button::kY, 3, 0x80, static_cast<std::uint32_t>(GamepadButton::kY)},
  };
  GamepadMapping m;
  m.deadman_buttons = static_cast<std::uint16_t>(Xbox360Button::kGuide);
  m.deadman_right_trigger = false;
  for (const ButtonCase& c : cases) {
    std::vector<std::uint8_t> b = Report(0);
    b[static_cast<std::size_t>(c.byte)] = c.mask;
    const Xbox360Report r = Parse(b);
    SCOPED_TRACE(std::string(Xbox360ButtonName(c.pad)));
    EXPECT_FALSE(Xbox360ButtonName(c.pad).empty());
    EXPECT_EQ(r.buttons, static_cast<std::uint16_t>(c.pad));
    EXPECT_TRUE(r.pressed(c.pad));
    const hal::GamepadState s = ToGamepadState(r, m, 0);
    EXPECT_EQ(s.buttons, c.hal);
    EXPECT_EQ(s.deadman, c.pad == Xbox360Button::kGuide);
  }
  // Bit 3 of byte 3 is unused by the pad and by the mapping.
  std::vector<std::uint8_t> b = Report(0);
  b[3] = 0x08;
  EXPECT_EQ(ToGamepadState(Parse(b), m, 0).buttons, 0u);
  // All together.
  const hal::GamepadState all = ToGamepadState(Parse(Report(0xffff)), m, 0);
  EXPECT_EQ(all.buttons, 0xffu);
}

TEST(Xbox360Report, TriggersAreBytes4And5) {
  const Xbox360Report r = Parse(Report(0, 17, 250));
  EXPECT_EQ(r.left_trigger, 17);
  EXPECT_EQ(r.right_trigger, 250);
}

TEST(Xbox360Report, AxisExtremesIncludingMinus32768) {
  GamepadMapping m;
  m.dead_zone = 0;
  for (int axis = 0; axis < 4; ++axis) {
    for (std::int16_t raw : {std::int16_t{-32768}, std::int16_t{32767}}) {
      Sticks s;
      (axis == 0 ? s.lx : axis == 1 ? s.ly : axis == 2 ? s.rx : s.ry) = raw;
      const Xbox360Report r = Parse(Report(0, 0, 0, s));
      const hal::GamepadState g = ToGamepadState(r, m, 0);
      SCOPED_TRACE(axis);
      EXPECT_DOUBLE_EQ(g.axes[static_cast<std::size_t>(axis)], raw < 0 ? -1.0 : 1.0);
      for (int other = 0; other < 4; ++other) {
        if (other != axis) {
          EXPECT_EQ(g.axes[static_cast<std::size_t>(other)], 0.0);
        }
      }
    }
  }
  EXPECT_DOUBLE_EQ(ScaleAxis(-32768), -1.0);
  EXPECT_DOUBLE_EQ(ScaleAxis(32767), 1.0);
  EXPECT_DOUBLE_EQ(ScaleAxis(0), 0.0);
  // With the default dead zone a full deflection still reaches 1.
  const hal::GamepadState g = ToGamepadState(Parse(Report(0, 0, 0, {-32768, 0, 0, 0})), {}, 0);
  EXPECT_DOUBLE_EQ(g.axes[0], -1.0);
}

TEST(Xbox360Report, LittleEndianStickBytes) {
  // 0x1234 = 4660 in bytes 6-7 as 34 12; -2 in bytes 12-13 as fe ff.
  std::vector<std::uint8_t> b = Report(0);
  b[6] = 0x34;
  b[7] = 0x12;
  b[12] = 0xfe;
  b[13] = 0xff;
  const Xbox360Report r = Parse(b);
  EXPECT_EQ(r.left_x, 0x1234);
  EXPECT_EQ(r.right_y, -2);
}

TEST(Xbox360Report, RadialDeadZone) {
  GamepadMapping m;
  m.dead_zone = 0.2;
  // Inside the zone, even on the diagonal where each axis alone is small.
  const auto small = static_cast<std::int16_t>(0.13 * 32767);
  hal::GamepadState s = ToGamepadState(Parse(Report(0, 0, 0, {small, small, 0, 0})), m, 0);
  EXPECT_EQ(s.axes[0], 0.0);
  EXPECT_EQ(s.axes[1], 0.0);
  // Radial, not per axis: 0.15 on x alone is inside, but x 0.15 with y 0.15 (0.21) is outside.
  const auto x15 = static_cast<std::int16_t>(std::lround(0.15 * 32767));
  s = ToGamepadState(Parse(Report(0, 0, 0, {x15, 0, 0, 0})), m, 0);
  EXPECT_EQ(s.axes[0], 0.0);
  s = ToGamepadState(Parse(Report(0, 0, 0, {x15, x15, 0, 0})), m, 0);
  EXPECT_GT(s.axes[0], 0.0);
  EXPECT_NEAR(s.axes[0], s.axes[1], 1e-12);
  // Rescaled: half-way between the zone's edge and full deflection reads 0.5.
  const auto mid = static_cast<std::int16_t>(std::lround(0.6 * 32767));
  s = ToGamepadState(Parse(Report(0, 0, 0, {0, 0, 0, static_cast<std::int16_t>(-mid)})), m, 0);
  EXPECT_NEAR(s.axes[3], -0.5, 1e-4);
  // A square-gate corner (magnitude sqrt 2) stays inside [-1, 1] and keeps its direction.
  s = ToGamepadState(Parse(Report(0, 0, 0, {0, 0, 32767, -32768})), m, 0);
  EXPECT_NEAR(s.axes[2], std::sqrt(0.5), 1e-4);
  EXPECT_NEAR(s.axes[3], -std::sqrt(0.5), 1e-4);
  EXPECT_LE(std::hypot(s.axes[2], s.axes[3]), 1.0 + 1e-12);
}

TEST(Xbox360Report, DefaultDeadmanIsRightShoulderOrRightTrigger) {
  const GamepadMapping m;
  EXPECT_TRUE(m.Validate().ok());
  EXPECT_TRUE(
      ToGamepadState(Parse(Report(static_cast<std::uint16_t>(Xbox360Button::kRightShoulder))), m, 0)
          .deadman);
  EXPECT_FALSE(
      ToGamepadState(Parse(Report(static_cast<std::uint16_t>(Xbox360Button::kLeftShoulder))), m, 0)
          .deadman);
  // Right trigger past half its travel (127.5 of 255).
  EXPECT_FALSE(ToGamepadState(Parse(Report(0, 0, 127)), m, 0).deadman);
  EXPECT_TRUE(ToGamepadState(Parse(Report(0, 0, 128)), m, 0).deadman);
  // The left trigger is not a deadman by default.
  EXPECT_FALSE(ToGamepadState(Parse(Report(0, 255, 0)), m, 0).deadman);
}

TEST(Xbox360Report, ConfiguredDeadman) {
  GamepadMapping m;
  m.deadman_buttons = static_cast<std::uint16_t>(Xbox360Button::kA);
  m.deadman_right_trigger = false;
  m.deadman_left_trigger = true;
  m.trigger_threshold = 0.9;
  EXPECT_FALSE(
      ToGamepadState(Parse(Report(static_cast<std::uint16_t>(Xbox360Button::kRightShoulder))), m, 0)
          .deadman);
  EXPECT_TRUE(
      ToGamepadState(Parse(Report(static_cast<std::uint16_t>(Xbox360Button::kA))), m, 0).deadman);
  EXPECT_FALSE(ToGamepadState(Parse(Report(0, 229, 255)), m, 0).deadman);
  EXPECT_TRUE(ToGamepadState(Parse(Report(0, 230, 0)), m, 0).deadman);
}

TEST(Xbox360Report, MappingValidation) {
  GamepadMapping m;
  m.dead_zone = 1.0;
  EXPECT_NE(m.Validate().message().find("gamepad.dead_zone"), std::string::npos);
  m = {};
  m.trigger_threshold = 0;
  EXPECT_NE(m.Validate().message().find("gamepad.trigger_threshold"), std::string::npos);
  m = {};
  m.deadman_buttons = 0;
  m.deadman_right_trigger = false;
  EXPECT_NE(m.Validate().message().find("gamepad.deadman"), std::string::npos);
}

TEST(Xbox360Report, OtherMessagesAreRefusedNamingTheByte) {
  // LED status (01 03 06) and rumble status (03 03 00) share the endpoint.
  auto led = ParseXbox360Report(std::vector<std::uint8_t>{0x01, 0x03, 0x06});
  ASSERT_FALSE(led.ok());
  EXPECT_EQ(led.status().code(), StatusCode::kParseError);
  EXPECT_NE(led.status().message().find("byte 0 (message type) is 0x01, expected 0x00"),
            std::string::npos)
      << led.status().message();
  auto rumble = ParseXbox360Report(std::vector<std::uint8_t>{0x03, 0x03, 0x00});
  ASSERT_FALSE(rumble.ok());
  EXPECT_NE(rumble.status().message().find("0x03"), std::string::npos);

  std::vector<std::uint8_t> b = Report(0);
  b[1] = 0x13;
  auto bad_len = ParseXbox360Report(b);
  ASSERT_FALSE(bad_len.ok());
  EXPECT_NE(bad_len.status().message().find("byte 1 (length) is 0x13, expected 0x14"),
            std::string::npos)
      << bad_len.status().message();

  b = Report(0);
  b.pop_back();
  auto short_report = ParseXbox360Report(b);
  ASSERT_FALSE(short_report.ok());
  EXPECT_NE(short_report.status().message().find("19 bytes, expected 20"), std::string::npos);
  b = Report(0);
  b.push_back(0);
  EXPECT_NE(ParseXbox360Report(b).status().message().find("21 bytes"), std::string::npos);
  EXPECT_NE(ParseXbox360Report({}).status().message().find("empty"), std::string::npos);
  EXPECT_NE(ParseXbox360Report(std::vector<std::uint8_t>{0x00}).status().message().find("byte 1"),
            std::string::npos);
}

}  // namespace
}  // namespace soi::cart::gamepad
