#include <gtest/gtest.h>

#include "soi/hw_sim/fault_command.hpp"
#include "soi/hw_sim/zlac8015d.hpp"

namespace soi::sim {
namespace {

FaultCommand Parse(std::string_view s) {
  auto r = ParseFaultCommand(s);
  EXPECT_TRUE(r.ok()) << s << ": " << r.status().ToString();
  return r.ok() ? r.value() : FaultCommand{};
}

std::string Error(std::string_view s) {
  auto r = ParseFaultCommand(s);
  EXPECT_FALSE(r.ok()) << s;
  return r.ok() ? "" : r.status().message();
}

TEST(FaultCommand, EveryKindParses) {
  EXPECT_EQ(Parse("failure drive off").kind, FaultKind::kDriveOff);
  EXPECT_EQ(Parse("failure drive off id 2").drive_id, 2);
  EXPECT_EQ(Parse("failure drive on").kind, FaultKind::kDriveOn);
  EXPECT_DOUBLE_EQ(Parse("failure drive crc 0.1").value, 0.1);
  EXPECT_EQ(Parse("failure drive wrong 0.5").kind, FaultKind::kDriveWrong);
  EXPECT_EQ(Parse("failure gpio lost").kind, FaultKind::kGpioLost);
  EXPECT_EQ(Parse("failure gpio ok").kind, FaultKind::kGpioOk);
  EXPECT_DOUBLE_EQ(Parse("failure drive latency 250").value, 250);
  const FaultCommand f = Parse("failure drive fault right over_current");
  EXPECT_EQ(f.fault_bits, zlac::kFaultOverCurrent);
  EXPECT_TRUE(f.right);
  EXPECT_FALSE(f.left);
  EXPECT_EQ(Parse("failure drive fault both 1056").fault_bits, 1056);
  const FaultCommand s = Parse("failure wheels slip 0.8 1.5");
  EXPECT_DOUBLE_EQ(s.value, 0.8);
  EXPECT_DOUBLE_EQ(s.duration_s, 1.5);
  EXPECT_EQ(Parse("failure camera stall 2").kind, FaultKind::kCameraStall);
  EXPECT_EQ(Parse("failure camera drop 0.2").kind, FaultKind::kCameraDrop);
  EXPECT_EQ(Parse("failure camera black 1").kind, FaultKind::kCameraBlack);
  EXPECT_EQ(Parse("failure camera ok").kind, FaultKind::kCameraOk);
  EXPECT_EQ(Parse("failure camera garbage 0.2").kind, FaultKind::kCameraGarbage);
  EXPECT_EQ(Parse("failure estop press").kind, FaultKind::kEstopPress);
  EXPECT_EQ(Parse("failure estop release").kind, FaultKind::kEstopRelease);
  EXPECT_TRUE(Parse("failure bumper front hit").front);
  EXPECT_EQ(Parse("failure bumper rear release").kind, FaultKind::kBumperRelease);
  EXPECT_DOUBLE_EQ(Parse("failure battery low").value, 0.05);
  EXPECT_DOUBLE_EQ(Parse("failure battery low 0.2").value, 0.2);
  EXPECT_EQ(Parse("failure disk full").kind, FaultKind::kDiskFull);
  EXPECT_EQ(Parse("failure power loss").kind, FaultKind::kPowerLoss);
}

TEST(FaultCommand, ScheduledTimeAndWhitespace) {
  const FaultCommand c = Parse("  failure\testop   press at 12.5 ");
  ASSERT_TRUE(c.at_s.has_value());
  EXPECT_DOUBLE_EQ(*c.at_s, 12.5);
  EXPECT_FALSE(Parse("failure estop press").at_s.has_value());
}

TEST(FaultCommand, ErrorsNameTheWordAndWhatWasExpected) {
  EXPECT_EQ(Error("failure drive crc 2"),
            "'failure drive crc 2': word 4 '2': expected a rate in [0, 1]");
  EXPECT_EQ(Error("failure drive crc"),
            "'failure drive crc': end of line after word 3: expected a rate in [0, 1]");
  EXPECT_NE(Error("failure toaster off").find("word 2 'toaster': expected a component"),
            std::string::npos);
  EXPECT_NE(Error("fail drive off").find("word 1 'fail': expected 'failure'"), std::string::npos);
  EXPECT_NE(Error("failure drive off id 0").find("expected a slave id 1..247"), std::string::npos);
  EXPECT_NE(Error("failure estop press now").find("word 4 'now': expected the end"),
            std::string::npos);
  EXPECT_NE(Error("failure estop press at -1").find("expected a time in seconds"),
            std::string::npos);
  EXPECT_NE(Error("failure drive crc nan").find("expected a rate"), std::string::npos);
  EXPECT_NE(Error("").find("expected 'failure'"), std::string::npos);
}

TEST(FaultCommand, ADriveIsAddressedById) {
  const FaultCommand dead = Parse("failure drive dead id 2");
  EXPECT_EQ(dead.kind, FaultKind::kDriveOff);
  ASSERT_TRUE(dead.drive_id.has_value());
  EXPECT_EQ(*dead.drive_id, 2);
  EXPECT_EQ(dead.ToString(), "failure drive off id 2");
  const FaultCommand bits = Parse("failure drive fault right overload id 7 at 1.5");
  EXPECT_TRUE(bits.right);
  EXPECT_FALSE(bits.left);
  ASSERT_TRUE(bits.drive_id.has_value());
  EXPECT_EQ(*bits.drive_id, 7);
  EXPECT_FALSE(Parse("failure drive fault left 4").drive_id.has_value());
  EXPECT_NE(Error("failure drive fault left 4 id 300").find("expected a slave id 1..247"),
            std::string::npos);
  EXPECT_NE(Error("failure drive fault left 4 slave 2").find("word 6 'slave': expected 'id'"),
            std::string::npos);
}

TEST(FaultCommand, ToStringRoundTrips) {
  for (const char* s :
       {"failure drive off id 3", "failure drive crc 0.25 at 3", "failure drive fault left 4",
        "failure wheels slip 0.5 2", "failure camera black 0.1", "failure bumper rear hit",
        "failure battery low 0.05", "failure power loss at 60", "failure drive fault both 16 id 2",
        "failure drive wrong 0.5", "failure gpio lost at 2", "failure gpio ok"}) {
    const FaultCommand c = Parse(s);
    const FaultCommand back = Parse(c.ToString());
    EXPECT_EQ(back.ToString(), c.ToString()) << s;
    EXPECT_EQ(c.ToString(), s);
  }
}

}  // namespace
}  // namespace soi::sim
