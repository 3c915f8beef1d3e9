// The camera backends' YAML options (every error located and named) and the V4L2 / libcamera
// backends' refusals when there is no camera: a missing node, a node that is not a V4L2
// capture device, no libcamera camera of the wanted id.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "soi/cart/camera/options.hpp"
#if SOI_CART_CAMERA_V4L2
#include "soi/cart/camera/v4l2_camera.hpp"
#endif

namespace soi::cart::cameras {
namespace {

using ::testing::HasSubstr;

config::Document Load(const std::string& text) {
  auto doc = config::Document::LoadString(text, "cartd.yaml");
  EXPECT_TRUE(doc.ok()) << doc.status().ToString();
  return std::move(doc).value();
}

TEST(CameraOptions, V4l2SectionIsRead) {
  const config::Document doc = Load(
      "camera: {type: v4l2, device: /dev/video2, width: 640, height: 480, pixel_format: yuyv,\n"
      "         fps: 30, buffers: 6, auto_exposure: false, exposure_us: 2500, gain: 2}\n");
  const V4l2Options o = ParseV4l2Options(doc.root()["camera"]);
  ASSERT_TRUE(doc.ok()) << doc.status().ToString();
  EXPECT_EQ(o.device, "/dev/video2");
  EXPECT_EQ(o.width, 640);
  EXPECT_EQ(o.height, 480);
  EXPECT_EQ(o.pixel_format, hal::PixelFormat::kYuyv);
  EXPECT_DOUBLE_EQ(o.fps, 30);
  EXPECT_EQ(o.buffers, 6);
  EXPECT_FALSE(o.auto_exposure);
  EXPECT_DOUBLE_EQ(o.exposure_us, 2500);
  EXPECT_DOUBLE_EQ(o.gain, 2);
}

TEST(CameraOptions, V4l2DefaultsWhenFieldsAreAbsent) {
  const config::Document doc = Load("camera: {type: v4l2}\n");
  const V4l2Options o = ParseV4l2Options(doc.root()["camera"]);
  ASSERT_TRUE(doc.ok());
  EXPECT_EQ(o.device, "/dev/video0");
  EXPECT_EQ(o.width, 1024);
  EXPECT_EQ(o.pixel_format, hal::PixelFormat::kMjpeg);
  EXPECT_DOUBLE_EQ(o.fps, 15);
}

TEST(CameraOptions, V4l2ErrorsAreLocatedAndNamed) {
  const config::Document doc = Load(
      "camera:\n"
      "  type: v4l2\n"
      "  devise: /dev/video0\n"
      "  pixel_format: h264\n"
      "  buffers: 1\n"
      "  fps: -3\n");
  ParseV4l2Options(doc.root()["camera"]);
  const std::string all = doc.status().message();
  EXPECT_EQ(doc.error_count(), 4u) << all;
  EXPECT_THAT(all, HasSubstr("cartd.yaml:3:"));
  EXPECT_THAT(all, HasSubstr("devise"));
  EXPECT_THAT(all, HasSubstr("device"));  // did you mean
  EXPECT_THAT(all, HasSubstr("camera.pixel_format"));
  EXPECT_THAT(all, HasSubstr("mjpeg"));
  EXPECT_THAT(all, HasSubstr("h264"));
  EXPECT_THAT(all, HasSubstr("camera.buffers"));
  EXPECT_THAT(all, HasSubstr("camera.fps"));
}

TEST(CameraOptions, NotAMapIsAnError) {
  const config::Document doc = Load("camera: v4l2\n");
  ParseV4l2Options(doc.root()["camera"]);
  EXPECT_FALSE(doc.ok());
  EXPECT_THAT(doc.status().message(), HasSubstr("camera"));
}

TEST(CameraOptions, LibcameraSectionAndErrors) {
  const config::Document good = Load(
      "camera: {type: libcamera, camera: '/base/soc/i2c0mux/imx477@1a', width: 2028, height: "
      "1520, pixel_format: yuyv, gain: 4}\n");
  const LibcameraOptions o = ParseLibcameraOptions(good.root()["camera"]);
  ASSERT_TRUE(good.ok()) << good.status().ToString();
  EXPECT_EQ(o.camera_id, "/base/soc/i2c0mux/imx477@1a");
  EXPECT_EQ(o.width, 2028);
  EXPECT_EQ(o.height, 1520);
  EXPECT_EQ(o.pixel_format, hal::PixelFormat::kYuyv);
  EXPECT_DOUBLE_EQ(o.gain, 4);

  const config::Document bad = Load("camera: {type: libcamera, device: /dev/video0, width: 0}\n");
  ParseLibcameraOptions(bad.root()["camera"]);
  const std::string all = bad.status().message();
  EXPECT_EQ(bad.error_count(), 2u) << all;
  EXPECT_THAT(all, HasSubstr("device"));
  EXPECT_THAT(all, HasSubstr("camera.width"));
}

TEST(CameraBackends, FactoriesFollowTheBuild) {
  ManualClock clock;
  auto v4l2 = MakeV4l2Camera(V4l2Options{}, clock);
  EXPECT_EQ(v4l2.ok(), V4l2Available());
  if (!v4l2.ok()) {
    EXPECT_THAT(v4l2.status().message(), HasSubstr("SOI_WITH_V4L2"));
  }
  auto lc = MakeLibcameraCamera(LibcameraOptions{}, clock);
  EXPECT_EQ(lc.ok(), LibcameraAvailable());
  if (!lc.ok()) {
    EXPECT_THAT(lc.status().message(), HasSubstr("SOI_WITH_LIBCAMERA"));
  }
}

#if SOI_CART_CAMERA_V4L2
TEST(V4l2Camera, NearestFrameSize) {
  const std::vector<FrameSize> offered = {{640, 480}, {1024, 1024}, {1280, 720}, {320, 240}};
  EXPECT_EQ(NearestFrameSize(offered, {1024, 1024}), (FrameSize{1024, 1024}));
  EXPECT_EQ(NearestFrameSize(offered, {1000, 1000}), (FrameSize{1024, 1024}));
  EXPECT_EQ(NearestFrameSize(offered, {300, 200}), (FrameSize{320, 240}));
  EXPECT_EQ(NearestFrameSize(offered, {1300, 700}), (FrameSize{1280, 720}));
  // A tie goes to the larger size.
  const std::vector<FrameSize> two = {{100, 100}, {200, 200}};
  EXPECT_EQ(NearestFrameSize(two, {150, 150}), (FrameSize{200, 200}));
  EXPECT_FALSE(NearestFrameSize({}, {640, 480}).has_value());
}

TEST(V4l2Camera, MissingDeviceIsNamed) {
  ManualClock clock;
  V4l2Options o;
  o.device = "/dev/soi-no-such-video-node";
  V4l2Camera cam(o, clock);
  const Status s = cam.Configure();
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
  EXPECT_THAT(s.message(), HasSubstr("/dev/soi-no-such-video-node"));
  EXPECT_THAT(s.message(), HasSubstr("No such file or directory"));
  EXPECT_EQ(cam.state(), hal::DeviceState::kError);
  EXPECT_TRUE(cam.Cleanup().ok());
}

TEST(V4l2Camera, ANodeThatIsNotAV4l2DeviceIsRefusedWithTheReason) {
  ManualClock clock;
  V4l2Options o;
  o.device = "/dev/null";
  V4l2Camera cam(o, clock);
  const Status s = cam.Configure();
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("v4l2:/dev/null"));
  EXPECT_THAT(s.message(), HasSubstr("not a V4L2 device"));
  EXPECT_THAT(s.message(), HasSubstr("VIDIOC_QUERYCAP"));
  hal::CameraFrame f;
  EXPECT_EQ(cam.Dequeue(0, &f).code(), StatusCode::kFailedPrecondition);
}
#endif

#if SOI_CART_CAMERA_LIBCAMERA
// No camera of this id exists anywhere: the error names what was looked for and what exists.
TEST(LibcameraCamera, NoCameraNamesWhatWasLookedForAndWhatExists) {
  ManualClock clock;
  LibcameraOptions o;
  o.camera_id = "soi-no-such-camera";
  auto cam = MakeLibcameraCamera(o, clock);
  ASSERT_TRUE(cam.ok());
  const Status s = (*cam)->Configure();
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("camera 'soi-no-such-camera'"));
  EXPECT_THAT(s.message(), HasSubstr("lists cameras:"));
  EXPECT_TRUE((*cam)->Cleanup().ok());
}
#endif

}  // namespace
}  // namespace soi::cart::cameras
