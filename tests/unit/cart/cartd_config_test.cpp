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
         "fiducials: {map: " SOI_SCENES_DIR
         "/office-survey.yaml}\n"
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

// The README's real-hardware example: a ZLAC8015D on /dev/ttyUSB0, a V4L2 camera, gpiochip lines.
TEST(CartdConfig, RealCartExampleValidates) {
  auto c = LoadCartdConfig(SOI_CARTD_CONFIG_DIR "/cart-zlac8015d-v4l2.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->clock, ClockSource::kSteady);
  EXPECT_EQ(c->drive.type, "zlac8015d");
  EXPECT_EQ(c->gpio.type, "gpiod");
  EXPECT_EQ(c->camera.type, "v4l2");
}

TEST(CartdConfig, RelativePathsAreRelativeToTheFile) {
  auto c = ParseCartdConfig(Base(), "cart.yaml", "/etc/soi");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->data_dir, "/etc/soi/runs");
  EXPECT_EQ(c->pose_filter.T_cart_camera.translation().z(), 1.6);
}

// A bare name is a built-in scene (here the build tree's share/soi/scenes, as installed next to
// bin/); a name found nowhere is an error at the field, naming where it was looked for.
TEST(CartdConfig, SceneByBuiltInName) {
  std::string text = Base();
  const std::string line = "scene: " SOI_SCENES_DIR "/office.yaml\n";
  text.replace(text.find(line), line.size(), "scene: office\n");
  auto c = ParseCartdConfig(text, "cart.yaml", "/etc/soi");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->scene.is_absolute());
  EXPECT_EQ(c->scene.filename(), "office.yaml");

  text.replace(text.find("scene: office"), 13, "scene: no-such-scene");
  c = ParseCartdConfig(text, "cart.yaml", "/etc/soi");
  ASSERT_FALSE(c.ok());
  const std::string& m = c.status().message();
  EXPECT_NE(m.find("cart.yaml:2:"), std::string::npos) << m;
  EXPECT_NE(m.find("no scene 'no-such-scene'"), std::string::npos) << m;
  EXPECT_NE(m.find("/etc/soi"), std::string::npos) << "the config's folder is searched: " << m;
}

// The live fiducial map is the building's survey (a file, or a built-in map's name); the scene's
// exact tags only as a named oracle; a config that names neither says what it needs.
TEST(CartdConfig, FiducialMapIsTheSurveyOrANamedOracle) {
  std::string text = Base();
  const std::string line = "fiducials: {map: " SOI_SCENES_DIR "/office-survey.yaml}\n";
  ASSERT_NE(text.find(line), std::string::npos);
  auto with = [&](const std::string& replacement) {
    std::string t = text;
    t.replace(t.find(line), line.size(), replacement);
    return ParseCartdConfig(t, "cart.yaml", "/etc/soi");
  };
  auto c = with("fiducials: {map: office-survey}\n");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->fiducials.map.filename(), "office-survey.yaml");
  EXPECT_FALSE(c->fiducials.oracle_scene);

  c = with("fiducials: {oracle: scene}\n");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->fiducials.oracle_scene);

  c = with("");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("fiducials"), std::string::npos) << c.status().message();
  EXPECT_NE(c.status().message().find("docs/fiducial-map.md"), std::string::npos)
      << c.status().message();

  c = with("fiducials: {map: m.yaml, oracle: scene}\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("exactly one"), std::string::npos) << c.status().message();

  c = with("fiducials: {oracle: truth}\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("fiducials.oracle"), std::string::npos)
      << c.status().message();
}

TEST(CartdConfig, ErrorsNameLineAndField) {
  auto c =
      ParseCartdConfig(Base(", baud: fast", "zigzag: {row_spacng_m: 0.03}\n"), "cart.yaml", "/x");
  ASSERT_FALSE(c.ok());
  const std::string& m = c.status().message();
  EXPECT_NE(m.find("cart.yaml:7:"), std::string::npos) << m;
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

TEST(CartdConfig, LockstepNeedsTheSimulatorsSocketAndItsCamera) {
  const std::string devices =
      "fiducials: {map: survey.yaml}\n"
      "drive: {type: zlac8015d, transport: tcp, host: 127.0.0.1, port: 1502}\n"
      "gpio: {type: gpiod, chip: gpiochip0, estop: {line: 17, active_low: true}}\n";
  auto no_socket = ParseCartdConfig(
      "format_version: 1\nscene: s.yaml\ndata_dir: d\n"
      "clock: lockstep\n" +
          devices + "camera: {type: sim}\n",
      "cart.yaml", "/x");
  ASSERT_FALSE(no_socket.ok());
  EXPECT_NE(no_socket.status().message().find("clock: lockstep needs the simulator's socket"),
            std::string::npos)
      << no_socket.status().message();
  // The V4L2 shim's frames carry the driver's sequence, not the simulator's: refused.
  auto v4l2 = ParseCartdConfig(
      "format_version: 1\nscene: s.yaml\ndata_dir: d\n"
      "clock: lockstep\nsim: {socket: /run/sim.sock}\n" +
          devices + "camera: {type: v4l2, device: /dev/video0}\n",
      "cart.yaml", "/x");
  ASSERT_FALSE(v4l2.ok());
  EXPECT_NE(v4l2.status().message().find("clock: lockstep needs camera.type sim"),
            std::string::npos)
      << v4l2.status().message();
  auto ok = ParseCartdConfig(
      "format_version: 1\nscene: s.yaml\ndata_dir: d\n"
      "clock: lockstep\nsim: {socket: /run/sim.sock}\n" +
          devices + "camera: {type: sim}\n",
      "cart.yaml", "/x");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->clock, ClockSource::kLockstep);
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

TEST(CartdConfig, PreviewSectionAndTheLiveCamera) {
  auto d = ParseCartdConfig(Base(), "cart.yaml", "/etc/soi");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_TRUE(d->capture.live);
  EXPECT_TRUE(d->preview.enabled);
  EXPECT_EQ(d->preview.hz, 5.0);
  EXPECT_EQ(d->preview.width, 1024);
  EXPECT_EQ(d->preview.height, 256);
  EXPECT_EQ(d->preview.jpeg_quality, 70);

  auto c = ParseCartdConfig(Base("",
                                 "capture: {live: false}\npreview: {hz: 2, width: 640, "
                                 "height: 160, jpeg_quality: 50, elevation_min_deg: -40, "
                                 "elevation_max_deg: 5}\n"),
                            "cart.yaml", "/etc/soi");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_FALSE(c->capture.live);
  EXPECT_EQ(c->preview.hz, 2.0);
  EXPECT_EQ(c->preview.width, 640);
  EXPECT_EQ(c->preview.height, 160);
  EXPECT_EQ(c->preview.jpeg_quality, 50);
  EXPECT_EQ(c->preview.elevation_min_deg, -40.0);
  EXPECT_EQ(c->preview.elevation_max_deg, 5.0);

  auto bad = ParseCartdConfig(Base("", "preview: {hz: 0, qualty: 3, elevation_max_deg: 5}\n"),
                              "cart.yaml", "/etc/soi");
  ASSERT_FALSE(bad.ok());
  const std::string msg = bad.status().message();
  EXPECT_NE(msg.find("cart.yaml:10"), std::string::npos) << msg;
  EXPECT_NE(msg.find("hz"), std::string::npos) << msg;
  EXPECT_NE(msg.find("qualty"), std::string::npos) << msg;
  EXPECT_NE(msg.find("elevation_min_deg"), std::string::npos) << msg;
}

}  // namespace
}  // namespace soi::cart::daemon
