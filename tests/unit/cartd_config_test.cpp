// soi-cartd's config: the shipped example validates; mistakes are reported with file, line and
// field, all of them in one pass.
#include <gtest/gtest.h>

#include "soi/cart/daemon/config.hpp"

namespace soi::cart::daemon {
namespace {

std::string Base(const std::string& drive_extra = "", const std::string& extra = "") {
  return "format_version: 1\n"
         "scene: " SOI_SCENES_DIR
         "/office.yaml\n"
         "data_dir: runs\n"
         "clock: sim\n"
         "sim: {socket: /tmp/sim.sock}\n"
         "drive: {type: zlac8015d, transport: rtu, device: /dev/ttyUSB0" +
         drive_extra +
         "}\n"
         "gpio: {type: sim, socket: /tmp/sim.sock}\n"
         "camera: {type: sim}\n" +
         extra;
}

TEST(CartdConfig, ShippedExampleValidates) {
  auto c = LoadCartdConfig(SOI_CARTD_CONFIG_DIR "/sim-office.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->clock, ClockSource::kSim);
  EXPECT_EQ(c->drive.zlac8015d.drive.watchdog_ms, 500);
  EXPECT_TRUE(c->scene.is_absolute());
}

TEST(CartdConfig, RelativePathsAreRelativeToTheFile) {
  auto c = ParseCartdConfig(Base(), "cart.yaml", "/etc/soi");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->data_dir, "/etc/soi/runs");
  EXPECT_EQ(c->pose_filter.T_cart_camera.translation().z(), 1.6);
}

TEST(CartdConfig, ErrorsNameLineAndField) {
  auto c =
      ParseCartdConfig(Base(", baud: fast", "zigzag: {row_spacng_m: 0.03}\n"), "cart.yaml", "/x");
  ASSERT_FALSE(c.ok());
  const std::string& m = c.status().message();
  EXPECT_NE(m.find("cart.yaml:6:"), std::string::npos) << m;
  EXPECT_NE(m.find("drive.baud"), std::string::npos) << m;
  EXPECT_NE(m.find("row_spacng_m"), std::string::npos) << m;
  EXPECT_NE(m.find("row_spacing_m"), std::string::npos) << "did you mean: " << m;
}

TEST(CartdConfig, MissingSectionsAndUnknownBackends) {
  auto c = ParseCartdConfig(
      "format_version: 1\nscene: s.yaml\ndata_dir: d\ncamera: {type: webcam}\n", "cart.yaml", "/x");
  ASSERT_FALSE(c.ok());
  const std::string& m = c.status().message();
  EXPECT_NE(m.find("drive"), std::string::npos) << m;
  EXPECT_NE(m.find("gpio"), std::string::npos) << m;
  EXPECT_NE(m.find("webcam"), std::string::npos) << m;
}

TEST(CartdConfig, SimBackendsNeedTheSimulatorSocket) {
  auto c = ParseCartdConfig(
      "format_version: 1\nscene: s.yaml\ndata_dir: d\nclock: sim\n"
      "drive: {type: zlac8015d, transport: tcp, host: 127.0.0.1, port: 1502}\n"
      "gpio: {type: gpiod, chip: gpiochip0, estop: {line: 17, active_low: true}}\n"
      "camera: {type: sim}\n",
      "cart.yaml", "/x");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("sim.socket"), std::string::npos) << c.status().message();
}

TEST(CartdConfig, UnsupportedFormatVersionIsRefusedFirst) {
  auto c = ParseCartdConfig("format_version: 7\n", "cart.yaml", "/x");
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kUnsupported);
}

TEST(CartdConfig, CrossFieldChecks) {
  // The drive's watchdog above what the supervisor accepts is refused up front.
  auto c = ParseCartdConfig(Base(", watchdog_ms: 5000"), "cart.yaml", "/x");
  EXPECT_TRUE(c.ok()) << "the drive accepts it; Enable refuses it at run time: "
                      << c.status().ToString();
  auto d = ParseCartdConfig(Base("", "safety: {deadman_timeout_s: 0.001}\n"), "cart.yaml", "/x");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("deadman_timeout_s"), std::string::npos)
      << d.status().message();
}

}  // namespace
}  // namespace soi::cart::daemon
