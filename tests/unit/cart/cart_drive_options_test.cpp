// The zlac8015d drive section of the cart config, and the checks the backend makes before it
// touches a port.
#include <gtest/gtest.h>

#include <string>

#include "soi/cart/drive/zlac8015d_drive.hpp"

namespace soi::cart::drive {
namespace {

struct Parsed {
  Zlac8015dOptions options;
  Status status;
};

Parsed Parse(const std::string& text) {
  auto doc = config::Document::LoadString(text, "cart.yaml");
  EXPECT_TRUE(doc.ok()) << doc.status().ToString();
  if (!doc.ok()) return {};
  Parsed p;
  p.options = ParseZlac8015dOptions(doc->root()["drive"]);
  p.status = doc->status();
  return p;
}

TEST(Zlac8015dOptions, RtuSectionWithEveryField) {
  const Parsed p = Parse(
      "drive:\n"
      "  type: zlac8015d\n"
      "  transport: rtu\n"
      "  device: /dev/ttyUSB1\n"
      "  baud: 57600\n"
      "  parity: even\n"
      "  data_bits: 8\n"
      "  stop_bits: 2\n"
      "  rs485: true\n"
      "  slave_id: 3\n"
      "  response_timeout_ms: 80\n"
      "  read_retries: 2\n"
      "  write_retries: 1\n"
      "  right_mirrored: false\n"
      "  status_read_period: 5\n"
      "  stop_timeout_ms: 1500\n"
      "  wheel_diameter_m: 0.2\n"
      "  track_width_m: 0.45\n"
      "  counts_per_revolution: 16384\n"
      "  watchdog_ms: 250\n"
      "  accel_ms: 400\n"
      "  decel_ms: 200\n"
      "  max_wheel_rad_s: 12.5\n");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  const Zlac8015dOptions& o = p.options;
  EXPECT_EQ(o.transport, ModbusTransport::kRtu);
  EXPECT_EQ(o.device, "/dev/ttyUSB1");
  EXPECT_EQ(o.baud, 57600);
  EXPECT_EQ(o.parity, 'E');
  EXPECT_EQ(o.stop_bits, 2);
  EXPECT_TRUE(o.rs485);
  EXPECT_EQ(o.slave_id, 3);
  EXPECT_EQ(o.response_timeout_ms, 80);
  EXPECT_EQ(o.read_retries, 2);
  EXPECT_EQ(o.write_retries, 1);
  EXPECT_FALSE(o.right_mirrored);
  EXPECT_EQ(o.status_read_period, 5);
  EXPECT_EQ(o.stop_timeout_ms, 1500);
  EXPECT_DOUBLE_EQ(o.drive.wheel_diameter_m, 0.2);
  EXPECT_DOUBLE_EQ(o.drive.track_width_m, 0.45);
  EXPECT_EQ(o.drive.counts_per_revolution, 16384);
  EXPECT_EQ(o.drive.watchdog_ms, 250);
  EXPECT_EQ(o.drive.accel_ms, 400);
  EXPECT_EQ(o.drive.decel_ms, 200);
  EXPECT_DOUBLE_EQ(o.drive.max_wheel_rad_s, 12.5);
}

TEST(Zlac8015dOptions, DefaultsAreSafe) {
  const Parsed p = Parse("drive: {type: zlac8015d, device: /dev/ttyUSB0}\n");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  EXPECT_EQ(p.options.transport, ModbusTransport::kRtu);
  EXPECT_EQ(p.options.write_retries, 0);  // a stale retried speed is worse than a stop
  EXPECT_TRUE(p.options.right_mirrored);
  EXPECT_GT(p.options.drive.watchdog_ms, 0);
  EXPECT_FALSE(p.options.rs485);
}

TEST(Zlac8015dOptions, TcpSection) {
  const Parsed p = Parse("drive: {type: zlac8015d, transport: tcp, host: 10.0.0.7, port: 5020}\n");
  ASSERT_TRUE(p.status.ok()) << p.status.ToString();
  EXPECT_EQ(p.options.transport, ModbusTransport::kTcp);
  EXPECT_EQ(p.options.host, "10.0.0.7");
  EXPECT_EQ(p.options.port, 5020);
}

TEST(Zlac8015dOptions, UnknownKeySuggestsTheNearestOne) {
  const Parsed p = Parse("drive: {device: /dev/ttyUSB0, slave_idd: 2}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("slave_idd"), std::string::npos) << p.status.message();
  EXPECT_NE(p.status.message().find("did you mean 'slave_id'"), std::string::npos)
      << p.status.message();
  EXPECT_NE(p.status.message().find("cart.yaml:1:"), std::string::npos) << p.status.message();
}

TEST(Zlac8015dOptions, MissingDeviceForRtuAndHostForTcp) {
  Parsed p = Parse("drive: {transport: rtu, baud: 115200}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("drive.device"), std::string::npos) << p.status.message();
  EXPECT_NE(p.status.message().find("missing required field"), std::string::npos);
  p = Parse("drive: {transport: tcp}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("drive.host"), std::string::npos) << p.status.message();
}

TEST(Zlac8015dOptions, SettingsOfTheOtherTransportAreErrors) {
  Parsed p = Parse("drive: {transport: rtu, device: /dev/ttyUSB0, host: 1.2.3.4}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("drive.host: applies to transport tcp only"), std::string::npos)
      << p.status.message();
  p = Parse("drive: {transport: tcp, host: 1.2.3.4, baud: 9600}\n");
  ASSERT_FALSE(p.status.ok());
  EXPECT_NE(p.status.message().find("drive.baud: applies to transport rtu only"), std::string::npos)
      << p.status.message();
}

TEST(Zlac8015dOptions, OutOfRangeAndWrongValuesNameTheField) {
  const Parsed p = Parse(
      "drive: {type: zlac8016, transport: rs232, device: /dev/ttyUSB0, slave_id: 300,\n"
      "        parity: mark, watchdog_ms: 40000, wheel_diameter_m: -1, counts_per_revolution: "
      "0}\n");
  ASSERT_FALSE(p.status.ok());
  const std::string& m = p.status.message();
  for (const char* field :
       {"drive.type", "drive.transport", "drive.slave_id", "drive.parity", "drive.watchdog_ms",
        "drive.wheel_diameter_m", "drive.counts_per_revolution"}) {
    EXPECT_NE(m.find(field), std::string::npos) << field << " not named in:\n" << m;
  }
}

TEST(Zlac8015dDrive, ConfigureRejectsBadOptionsBeforeOpeningAnything) {
  Zlac8015dOptions o;
  o.device = "/nonexistent/tty";
  o.drive.watchdog_ms = 50000;
  ManualClock clock;
  Zlac8015dDrive d(o, clock);
  const Status s = d.Configure();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("watchdog_ms"), std::string::npos) << s.ToString();
  EXPECT_EQ(d.state(), hal::DeviceState::kError);
}

TEST(Zlac8015dDrive, MissingSerialDeviceIsNamed) {
  Zlac8015dOptions o;
  o.device = "/nonexistent/ttyUSB9";
  ManualClock clock;
  Zlac8015dDrive d(o, clock);
  EXPECT_EQ(d.name(), "zlac8015d:/nonexistent/ttyUSB9@1");
  const Status s = d.Configure();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/ttyUSB9: cannot open"), std::string::npos)
      << s.ToString();
}

TEST(Zlac8015dDrive, CyclicCallsRefusedWhenNotActive) {
  ManualClock clock;
  Zlac8015dDrive d(Zlac8015dOptions{}, clock);
  hal::DriveFeedback fb;
  EXPECT_EQ(d.Write({1, 1}).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(d.Read(&fb).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(d.ClearFaults().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(d.EmergencyStop().code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace soi::cart::drive
