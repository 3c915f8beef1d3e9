// The libusb backend's options, and the backend on a machine without the pad: these machines
// have no Xbox 360 pad (often no USB bus at all), so transfers and hot-plug are not exercised.
#include <gtest/gtest.h>

#include "soi/cart/gamepad/usb_gamepad.hpp"
#include "yaml_test_util.hpp"

namespace soi::cart::gamepad {
namespace {

using Parsed = test::ParsedSection<UsbGamepadOptions>;

Parsed Parse(const std::string& yaml) {
  return test::ParseSection(yaml, "gamepad", ParseUsbGamepadOptions);
}

TEST(UsbGamepadOptions, Defaults) {
  const Parsed p = Parse("gamepad: {type: usb}\n");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  EXPECT_EQ(p.options.vendor_id, 0x045e);
  EXPECT_EQ(p.options.product_id, 0x028e);
  EXPECT_EQ(p.options.interface_number, 0);
  EXPECT_FALSE(p.options.required);
  EXPECT_EQ(p.options.mapping.deadman_buttons,
            static_cast<std::uint16_t>(Xbox360Button::kRightShoulder));
  EXPECT_TRUE(p.options.mapping.deadman_right_trigger);
  EXPECT_TRUE(p.options.Validate().ok());
}

TEST(UsbGamepadOptions, FullSection) {
  const Parsed p = Parse(R"(
gamepad:
  type: usb
  device: 0e6f:0213
  interface: 1
  dead_zone: 0.25
  deadman: [a, left_shoulder, left_trigger]
  trigger_threshold: 0.8
  reopen_ms: 250
  required: true
)");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  const UsbGamepadOptions& o = p.options;
  EXPECT_EQ(o.vendor_id, 0x0e6f);
  EXPECT_EQ(o.product_id, 0x0213);
  EXPECT_EQ(o.interface_number, 1);
  EXPECT_DOUBLE_EQ(o.mapping.dead_zone, 0.25);
  EXPECT_EQ(o.mapping.deadman_buttons,
            static_cast<std::uint16_t>(Xbox360Button::kA) |
                static_cast<std::uint16_t>(Xbox360Button::kLeftShoulder));
  EXPECT_TRUE(o.mapping.deadman_left_trigger);
  EXPECT_FALSE(o.mapping.deadman_right_trigger);
  EXPECT_DOUBLE_EQ(o.mapping.trigger_threshold, 0.8);
  EXPECT_EQ(o.reopen_ms, 250);
  EXPECT_TRUE(o.required);
}

TEST(UsbGamepadOptions, SingleDeadmanName) {
  const Parsed p = Parse("gamepad: {deadman: right_trigger}\n");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  EXPECT_EQ(p.options.mapping.deadman_buttons, 0);
  EXPECT_TRUE(p.options.mapping.deadman_right_trigger);
}

TEST(UsbGamepadOptions, ErrorsNameTheField) {
  Parsed p = Parse("gamepad: {device: 45e:28e}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("gamepad.device"), std::string::npos) << p.status.message();
  EXPECT_NE(p.status.message().find("045e:028e"), std::string::npos);
  p = Parse("gamepad: {deadman: [rb]}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("gamepad.deadman[0]"), std::string::npos) << p.status.message();
  EXPECT_NE(p.status.message().find("right_shoulder"), std::string::npos);
  p = Parse("gamepad: {dead_zon: 0.1}\n");
  EXPECT_NE(p.status.message().find("did you mean 'dead_zone'"), std::string::npos)
      << p.status.message();
  EXPECT_FALSE(Parse("gamepad: {dead_zone: 1.5}\n").status.ok());
  EXPECT_FALSE(Parse("gamepad: {type: sim}\n").status.ok());
  EXPECT_FALSE(Parse("gamepad: {deadman: []}\n").status.ok());
}

#ifdef SOI_NO_LIBUSB
TEST(UsbGamepad, UnsupportedWithoutLibusb) {
  ManualClock clock;
  EXPECT_FALSE(UsbGamepadAvailable());
  EXPECT_EQ(CreateUsbGamepad({}, clock).status().code(), StatusCode::kUnsupported);
}
#else
TEST(UsbGamepad, AvailableInThisBuild) {
  EXPECT_TRUE(UsbGamepadAvailable());
}

TEST(UsbGamepad, RequiredPadThatIsNotPluggedInIsNamed) {
  ManualClock clock;
  UsbGamepadOptions o;
  o.vendor_id = 0x045e;
  o.product_id = 0x028e;
  o.required = true;
  auto pad = CreateUsbGamepad(o, clock);
  ASSERT_TRUE(pad.ok()) << pad.status().ToString();
  EXPECT_EQ((*pad)->name(), "usb:045e:028e");
  const Status s = (*pad)->Configure();
  if (s.ok()) GTEST_SKIP() << "an Xbox 360 pad is plugged into this machine";
  EXPECT_NE(s.message().find("usb:045e:028e"), std::string::npos) << s.message();
  EXPECT_EQ((*pad)->state(), hal::DeviceState::kError);
  EXPECT_TRUE((*pad)->Cleanup().ok());
}

TEST(UsbGamepad, AbsentPadReadsDisconnectedNotAnError) {
  ManualClock clock(5'000);
  UsbGamepadOptions o;
  o.product_id = 0xfffe;  // no such pad anywhere
  auto pad = CreateUsbGamepad(o, clock);
  ASSERT_TRUE(pad.ok());
  const Status c = (*pad)->Configure();
  if (!c.ok()) {
    // libusb itself could not start (no USB subsystem in this container).
    EXPECT_EQ(c.code(), StatusCode::kUnavailable) << c.ToString();
    EXPECT_NE(c.message().find("libusb_init"), std::string::npos) << c.message();
    GTEST_SKIP() << c.message();
  }
  ASSERT_TRUE((*pad)->Activate().ok());
  hal::GamepadState s;
  s.connected = true;
  ASSERT_TRUE((*pad)->Poll(&s).ok());
  EXPECT_FALSE(s.connected);
  EXPECT_FALSE(s.deadman);
  EXPECT_EQ(s.stamp_ns, 5'000);
  ASSERT_TRUE((*pad)->Deactivate().ok());
  ASSERT_TRUE((*pad)->Cleanup().ok());
}

TEST(UsbGamepad, PollNeedsActive) {
  ManualClock clock;
  auto pad = CreateUsbGamepad({}, clock);
  ASSERT_TRUE(pad.ok());
  hal::GamepadState s;
  EXPECT_EQ((*pad)->Poll(&s).code(), StatusCode::kFailedPrecondition);
}
#endif

}  // namespace
}  // namespace soi::cart::gamepad
