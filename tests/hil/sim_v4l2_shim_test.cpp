// The cart's V4L2 camera backend, unchanged, against soi-sim through the V4L2 shim (this binary
// runs with LD_PRELOAD=libsoi_v4l2_shim.so; soi-sim is a lockstep child process at 128 x 128,
// 20 Hz): capabilities and negotiation, MJPEG frames that decode to a RenderAt of the true pose
// at their stamp (PSNR bound), YUYV whose luma is exactly the JFIF luma of that render,
// sequence gaps for injected and buffer-starved drops, a stalled camera timing out, and
// manual exposure read back from the controls.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim_process.hpp"
#include "sim_spin.hpp"
#include "soi/cart/camera/v4l2_camera.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/common/image/metrics.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::cart::cameras {
namespace {

using hal::CameraFrame;
using hal::PixelFormat;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPeriod = 50 * kMs;    // --camera-rate 20
constexpr std::int64_t kWait = 10'000 * kMs;  // a frame that is due arrives well within this
constexpr int kSize = 128;
constexpr const char* kDevice = "/dev/video-soi-sim";  // the shim's default path

// soi-sim in lockstep on the office scene; killed and reaped at the end.
class Sim {
 public:
  Sim()
      : sock_(sim::hil::TempPath("soi-v4l2-ctl")),
        // The nominal camera exactly (--camera-assembly ideal): the transport is under test.
        process_({"--scene", "office", "--control", sock_, "--camera-size", "128x128",
                  "--camera-assembly", "ideal", "--camera-rate", "20", "--modbus-tcp",
                  "127.0.0.1:0", "--seed", "1", "--lockstep"}) {}
  ~Sim() { std::filesystem::remove(sock_); }
  bool WaitReady() { return process_.WaitReady(); }
  const std::string& sock() const { return sock_; }
  int tcp_port() const { return process_.tcp_port(); }

 private:
  std::string sock_;
  sim::hil::SimProcess process_;
};

// A simulator, a control client, and the V4L2 backend on the shim's node (configured).
struct Rig {
  explicit Rig(PixelFormat format = PixelFormat::kMjpeg) {
    if (!sim.WaitReady()) return;
    auto c = sim::SimClient::Connect(sim.sock(), "v4l2-test");
    if (!c.ok()) return;
    control = std::move(c).value();
    setenv("SOI_V4L2_SHIM_SIM_SOCKET", sim.sock().c_str(), 1);
    V4l2Options o;
    o.device = kDevice;
    o.width = kSize;
    o.height = kSize;
    o.pixel_format = format;
    o.fps = 20;
    camera = std::make_unique<V4l2Camera>(o, SteadyClock::Instance());
    configured = camera->Configure();
  }
  // Steps the simulator to grid time k (k * kPeriod) and takes the frame due there.
  Status FrameAt(std::int64_t k, CameraFrame* f) {
    if (auto t = control->StepTo(k * kPeriod); !t.ok()) return t.status();
    return camera->Dequeue(kWait, f);
  }
  // Configured -> streaming, with the first frame (grid time 1, sequence 0) taken and given back.
  Status StreamPastFirstFrame() {
    SOI_RETURN_IF_ERROR(configured);
    SOI_RETURN_IF_ERROR(camera->Activate());
    CameraFrame f;
    SOI_RETURN_IF_ERROR(FrameAt(1, &f));
    if (f.sequence != 0)
      return Internal("the first frame has sequence " + std::to_string(f.sequence));
    return camera->Requeue(f.buffer_id);
  }
  Sim sim;
  std::unique_ptr<sim::SimClient> control;
  std::unique_ptr<V4l2Camera> camera;
  Status configured = Internal("not started");
};

// The stream's camera (docs/simulator.md: an ideal paraboloid filling the image, centred).
::soi::camera::CameraSpec StreamSpec() {
  ::soi::camera::CameraSpec spec;
  spec.model = "paraboloid";
  spec.width = kSize;
  spec.height = kSize;
  spec.parameters = {
      {"focal_radius", 0.5 * kSize}, {"cx", 0.5 * (kSize - 1)}, {"cy", 0.5 * (kSize - 1)}};
  return spec;
}

// The renderer seed of the frame of grid index k (due at k * kPeriod) with --seed 1:
// base * 0x9E3779B97F4A7C15 + k (docs/simulator.md, frame stream). The frame's FrameReady, which
// names its seed, goes to the camera's owner (the shim's connection), not to `control`.
std::uint64_t SeedOf(std::int64_t grid_index) {
  constexpr std::uint64_t kBase = 1;  // --seed 1, no --camera-seed
  return kBase * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(grid_index);
}

// A render of the true pose at `t_ns` with the seed of the frame of grid index `grid_index`.
Result<image::Image> RenderTruth(sim::SimClient& control, std::int64_t t_ns,
                                 std::int64_t grid_index) {
  SOI_ASSIGN_OR_RETURN(sim::SimTruth truth, control.TruthAt(t_ns));
  return control.RenderAt(StreamSpec(), truth.camera, SeedOf(grid_index));
}

TEST(SimV4l2Shim, CapabilitiesAndNegotiation) {
  Rig rig;
  ASSERT_TRUE(rig.configured.ok()) << rig.configured.ToString();
  V4l2Camera& cam = *rig.camera;
  EXPECT_EQ(cam.name(), std::string("v4l2:") + kDevice);
  EXPECT_EQ(cam.driver(), "soi-v4l2-shim");
  EXPECT_EQ(cam.format().width, kSize);
  EXPECT_EQ(cam.format().pixel_format, PixelFormat::kMjpeg);
  EXPECT_DOUBLE_EQ(cam.format().fps, 20.0);
  for (const std::string& w : cam.warnings()) EXPECT_EQ(w.find("control"), std::string::npos) << w;
  // 1024 x 1024 is not offered: the nearest (the only) size is picked and the change reported.
  hal::FrameFormat wanted;
  wanted.width = 1024;
  wanted.height = 1024;
  wanted.pixel_format = PixelFormat::kYuyv;
  wanted.fps = 15;
  auto got = cam.Negotiate(wanted);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->width, kSize);
  EXPECT_EQ(got->height, kSize);
  EXPECT_EQ(got->pixel_format, PixelFormat::kYuyv);
  EXPECT_DOUBLE_EQ(got->fps, 20.0);  // the simulator's rate is fixed
  ASSERT_FALSE(cam.warnings().empty());
  EXPECT_NE(cam.warnings().back().find("wanted 1024x1024"), std::string::npos)
      << cam.warnings().back();
  // A second open of the node is refused while the first holds it.
  V4l2Options o = cam.options();
  V4l2Camera second(o, SteadyClock::Instance());
  const Status s = second.Configure();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.ToString();
  EXPECT_NE(s.message().find("Device or resource busy"), std::string::npos) << s.ToString();
  ASSERT_TRUE(cam.Activate().ok());
  EXPECT_EQ(cam.Negotiate(wanted).status().code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(cam.Deactivate().ok());
  ASSERT_TRUE(cam.Cleanup().ok());
}

TEST(SimV4l2Shim, MjpegFramesAreRenderAtOfTheTruePoseAtTheirStamp) {
  Rig rig;
  ASSERT_TRUE(rig.configured.ok()) << rig.configured.ToString();
  sim::hil::SpinInPlace(rig.sim.tcp_port());
  ASSERT_TRUE(rig.camera->Activate().ok());
  std::int64_t offset = 0;  // frame stamp - simulator stamp: constant (the documented mapping)
  for (std::int64_t k = 1; k <= 4; ++k) {
    ASSERT_EQ(rig.control->StepTo(k * kPeriod).value(), k * kPeriod);
    CameraFrame f;
    const Status s = rig.camera->Dequeue(kWait, &f);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(k - 1));
    EXPECT_EQ(f.format.pixel_format, PixelFormat::kMjpeg);
    if (k == 1) {
      offset = f.stamp_ns - kPeriod;
      // On CLOCK_MONOTONIC (SteadyClock here): the frame is recent, not from another epoch.
      EXPECT_LT(std::llabs(SteadyClock::Instance().NowNs() - f.stamp_ns), 60 * kNanosPerSecond);
    }
    EXPECT_EQ(f.stamp_ns - offset, k * kPeriod);
    auto decoded = image::DecodeJpeg(f.data, {});
    ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
    ASSERT_EQ(decoded->width(), kSize);
    auto truth = RenderTruth(*rig.control, k * kPeriod, k);
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    auto psnr = image::ComputePsnr(decoded->view(), truth->view());
    ASSERT_TRUE(psnr.ok()) << psnr.status().ToString();
    EXPECT_GT(psnr->psnr, 30.0) << "frame " << f.sequence;
    // A frame of another pose is far off: the bound tells poses apart.
    if (k > 1) {
      auto other = RenderTruth(*rig.control, (k - 1) * kPeriod, k);
      ASSERT_TRUE(other.ok());
      EXPECT_LT(image::ComputePsnr(decoded->view(), other->view())->psnr, psnr->psnr);
    }
    ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
  }
  EXPECT_EQ(rig.camera->stats().frames, 4u);
  EXPECT_EQ(rig.camera->stats().sequence_gaps, 0u);
  ASSERT_TRUE(rig.camera->Deactivate().ok());
}

TEST(SimV4l2Shim, YuyvLumaIsExactlyTheJfifLumaOfTheRender) {
  Rig rig(PixelFormat::kYuyv);
  ASSERT_TRUE(rig.configured.ok()) << rig.configured.ToString();
  ASSERT_EQ(rig.camera->format().pixel_format, PixelFormat::kYuyv);
  ASSERT_TRUE(rig.camera->Activate().ok());
  for (std::int64_t k = 1; k <= 2; ++k) {
    ASSERT_TRUE(rig.control->StepTo(k * kPeriod).ok());
    CameraFrame f;
    ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
    ASSERT_EQ(f.data.size(), static_cast<std::size_t>(kSize * kSize * 2));
    auto truth = RenderTruth(*rig.control, k * kPeriod, k);
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    std::size_t differ = 0;
    for (int y = 0; y < kSize; ++y) {
      const std::uint8_t* rgb = truth->view().row(y);
      for (int x = 0; x < kSize; ++x) {
        const std::uint8_t* px = rgb + std::ptrdiff_t{3} * x;
        const int r = px[0], g = px[1], b = px[2];
        const int luma = (19595 * r + 38470 * g + 7471 * b + 32768) >> 16;
        differ += f.data[static_cast<std::size_t>(2 * (y * kSize + x))] != luma;
      }
    }
    EXPECT_EQ(differ, 0u) << "frame " << f.sequence;
    ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
  }
  ASSERT_TRUE(rig.camera->Deactivate().ok());
}

TEST(SimV4l2Shim, DroppedFramesShowAsSequenceGaps) {
  Rig rig;
  const Status started = rig.StreamPastFirstFrame();
  ASSERT_TRUE(started.ok()) << started.ToString();
  CameraFrame f;
  // The simulator drops frames 1 and 2.
  ASSERT_TRUE(rig.control->InjectFault("failure camera drop 1").ok());
  ASSERT_TRUE(rig.control->StepTo(3 * kPeriod).ok());
  ASSERT_TRUE(rig.control->InjectFault("failure camera ok").ok());
  ASSERT_TRUE(rig.FrameAt(4, &f).ok());
  EXPECT_EQ(f.sequence, 3u);
  EXPECT_EQ(rig.camera->stats().sequence_gaps, 2u);
  // Holding every buffer: the driver has nowhere to put frames and drops them, as a UVC
  // camera does; the gap shows it once buffers come back.
  std::vector<CameraFrame> held = {f};
  const int buffers = rig.camera->options().buffers;
  for (int k = 5; k < 5 + buffers - 1; ++k) {
    ASSERT_TRUE(rig.FrameAt(k, &f).ok());
    held.push_back(f);
  }
  const std::int64_t starved = 5 + buffers - 1;
  ASSERT_TRUE(rig.control->StepTo((starved + 1) * kPeriod).ok());  // two frames, no buffer
  EXPECT_EQ(rig.camera->Dequeue(300 * kMs, &f).code(), StatusCode::kTimeout);
  for (const CameraFrame& h : held) ASSERT_TRUE(rig.camera->Requeue(h.buffer_id).ok());
  ASSERT_TRUE(rig.FrameAt(starved + 2, &f).ok());
  EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(starved + 1));
  EXPECT_EQ(rig.camera->stats().sequence_gaps, 4u);
  ASSERT_TRUE(rig.camera->Deactivate().ok());
}

TEST(SimV4l2Shim, AStalledCameraTimesOut) {
  Rig rig;
  const Status started = rig.StreamPastFirstFrame();
  ASSERT_TRUE(started.ok()) << started.ToString();
  CameraFrame f;
  ASSERT_TRUE(rig.control->InjectFault("failure camera stall 1").ok());
  ASSERT_TRUE(rig.control->StepTo(10 * kPeriod).ok());
  const Status s = rig.camera->Dequeue(300 * kMs, &f);
  EXPECT_EQ(s.code(), StatusCode::kTimeout) << s.ToString();
  EXPECT_NE(s.message().find(kDevice), std::string::npos) << s.message();
  ASSERT_TRUE(rig.FrameAt(21, &f).ok());  // the stall is over
  EXPECT_EQ(f.sequence, 1u);              // stalled frames were never taken: no gap
  ASSERT_TRUE(rig.camera->Deactivate().ok());
}

TEST(SimV4l2Shim, ManualExposureIsSetAndReadBackThroughTheControls) {
  Rig rig;
  ASSERT_TRUE(rig.configured.ok()) << rig.configured.ToString();
  hal::Exposure e;
  e.automatic = false;
  e.exposure_us = 2000;
  e.gain = 2.0;
  ASSERT_TRUE(rig.camera->SetExposure(e).ok());
  e.exposure_us = 0;
  EXPECT_EQ(rig.camera->SetExposure(e).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(rig.camera->Activate().ok());
  CameraFrame f;
  ASSERT_TRUE(rig.FrameAt(1, &f).ok());
  EXPECT_FALSE(f.exposure.automatic);
  EXPECT_DOUBLE_EQ(f.exposure.exposure_us, 2000);
  EXPECT_DOUBLE_EQ(f.exposure.gain, 2.0);
  ASSERT_TRUE(rig.camera->Deactivate().ok());
}

// The shim answers raw ioctls with the errno a driver gives.
TEST(SimV4l2Shim, RawIoctlsGetTheDriversErrnos) {
  Sim sim;
  ASSERT_TRUE(sim.WaitReady());
  unsetenv("SOI_V4L2_SHIM_SIM_SOCKET");
  EXPECT_LT(::open(kDevice, O_RDWR), 0);  // no simulator named
  EXPECT_EQ(errno, ENODEV);
  setenv("SOI_V4L2_SHIM_SIM_SOCKET", sim.sock().c_str(), 1);
  const int fd = ::open(kDevice, O_RDWR | O_NONBLOCK);
  ASSERT_GE(fd, 0) << ErrnoText(errno);
  v4l2_edid edid{};
  EXPECT_LT(::ioctl(fd, VIDIOC_G_EDID, &edid), 0);
  EXPECT_EQ(errno, ENOTTY);  // unknown ioctl
  v4l2_fmtdesc desc{};
  desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  desc.index = 2;
  EXPECT_LT(::ioctl(fd, VIDIOC_ENUM_FMT, &desc), 0);
  EXPECT_EQ(errno, EINVAL);  // past the last format
  v4l2_control ctl{};
  ctl.id = V4L2_CID_GAIN;
  ctl.value = 99999;
  EXPECT_LT(::ioctl(fd, VIDIOC_S_CTRL, &ctl), 0);
  EXPECT_EQ(errno, ERANGE);
  v4l2_requestbuffers req{};
  req.count = 2;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  ASSERT_EQ(::ioctl(fd, VIDIOC_REQBUFS, &req), 0);
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  EXPECT_LT(::ioctl(fd, VIDIOC_S_FMT, &f), 0);
  EXPECT_EQ(errno, EBUSY);  // buffers allocated
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    ASSERT_EQ(::ioctl(fd, VIDIOC_QBUF, &b), 0);
    EXPECT_LT(::ioctl(fd, VIDIOC_QBUF, &b), 0);
    EXPECT_EQ(errno, EINVAL);  // already queued
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(::ioctl(fd, VIDIOC_STREAMON, &type), 0);
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  EXPECT_LT(::ioctl(fd, VIDIOC_DQBUF, &b), 0);
  EXPECT_EQ(errno, EAGAIN);  // O_NONBLOCK, no frame yet
  char byte = 0;
  EXPECT_LT(::read(fd, &byte, 1), 0);
  EXPECT_EQ(errno, EINVAL);  // no read I/O
  ASSERT_EQ(::ioctl(fd, VIDIOC_STREAMOFF, &type), 0);
  EXPECT_EQ(::close(fd), 0);
}

}  // namespace
}  // namespace soi::cart::cameras
