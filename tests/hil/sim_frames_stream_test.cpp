// soi-sim's camera frame stream as a process, read through the cart's `sim` camera backend
// (SimCameraSource) in lockstep: frames due at exact simulator times with consecutive sequence
// numbers, pixels equal to a RenderAt of the true pose at the stamp, a full ring drops and
// counts, camera faults (stall, drop, black) and malformed ReleaseFrame requests.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "sim_process.hpp"
#include "sim_spin.hpp"
#include "soi/cart/backends/sim/sim_camera_source.hpp"
#include "soi/common/camera/camera_spec_yaml.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::sim {
namespace {

namespace pb = ::soi::v1::sim;
using hal::CameraFrame;
using hal::PixelFormat;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPeriod = 50 * kMs;    // --camera-rate 20
constexpr std::int64_t kWait = 10'000 * kMs;  // a frame that is due arrives well within this

using hil::TempPath;

// soi-sim in lockstep on the office scene with a small camera; killed and reaped at the end.
class Sim {
 public:
  explicit Sim(std::vector<std::string> extra = {}, bool lockstep = true)
      : sock_(TempPath("soi-frames-ctl")), process_(Args(sock_, std::move(extra), lockstep)) {}
  ~Sim() { std::filesystem::remove(sock_); }

  bool WaitReady() { return process_.WaitReady(); }
  const std::string& sock() const { return sock_; }
  int tcp_port() const { return process_.tcp_port(); }

 private:
  static std::vector<std::string> Args(const std::string& sock, std::vector<std::string> extra,
                                       bool lockstep) {
    std::vector<std::string> args = {"--scene",       "office",     "--control",     sock,
                                     "--camera-size", "128x128",    "--camera-rate", "20",
                                     "--modbus-tcp",  "127.0.0.1:0"};
    if (lockstep) args.push_back("--lockstep");
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  std::string sock_;
  hil::SimProcess process_;
};

// A started simulator, a control client and an active camera.
struct Rig {
  explicit Rig(std::vector<std::string> extra = {}, bool lockstep = true)
      : sim(std::move(extra), lockstep) {
    if (!sim.WaitReady()) return;
    auto c = SimClient::Connect(sim.sock(), "frames-test");
    if (!c.ok()) return;
    control = std::move(c).value();
    camera = std::make_unique<SimCameraSource>(sim.sock());
    ready = camera->Configure().ok() && camera->Activate().ok();
  }
  Sim sim;
  std::unique_ptr<SimClient> control;
  std::unique_ptr<SimCameraSource> camera;
  bool ready = false;
};

camera::CameraSpec SpecOf(const pb::CameraInfo& info) {
  camera::CameraSpec spec;
  spec.model = info.model();
  spec.width = info.width();
  spec.height = info.height();
  spec.parameters = {info.parameters().begin(), info.parameters().end()};
  return spec;
}

geom::SE3d PoseOf(const soi::v1::Pose3& p) {
  return geom::SE3d(geom::SE3d::Quat(p.qw(), p.qx(), p.qy(), p.qz()),
                    geom::Vec3d(p.tx(), p.ty(), p.tz()));
}

TEST(SimFrames, LifecycleNameAndNegotiation) {
  Sim sim;
  ASSERT_TRUE(sim.WaitReady());
  SimCameraSource cam(sim.sock());
  EXPECT_EQ(cam.name(), "sim:camera@" + sim.sock());
  CameraFrame f;
  EXPECT_EQ(cam.Dequeue(0, &f).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(cam.Configure().ok());
  hal::FrameFormat wanted;
  wanted.pixel_format = PixelFormat::kGray8;
  auto got = cam.Negotiate(wanted);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->width, 128);
  EXPECT_EQ(got->height, 128);
  EXPECT_EQ(got->pixel_format, PixelFormat::kGray8);
  EXPECT_DOUBLE_EQ(got->fps, 20.0);
  // A second camera client is refused: one owner at a time.
  SimCameraSource other(sim.sock());
  EXPECT_FALSE(other.Configure().ok());
  EXPECT_EQ(other.state(), hal::DeviceState::kError);
  ASSERT_TRUE(other.Cleanup().ok());
  ASSERT_TRUE(cam.Activate().ok());
  auto control = SimClient::Connect(sim.sock()).value();
  ASSERT_TRUE(control->StepTo(kPeriod).ok());
  ASSERT_TRUE(cam.Dequeue(kWait, &f).ok());
  EXPECT_EQ(f.format.pixel_format, PixelFormat::kGray8);
  EXPECT_EQ(f.data.size(), 128u * 128u);
  EXPECT_TRUE(cam.Requeue(f.buffer_id).ok());
  EXPECT_FALSE(cam.Requeue(f.buffer_id).ok());  // not lent any more
  // Deactivated: no frames are rendered.
  ASSERT_TRUE(cam.Deactivate().ok());
  ASSERT_TRUE(control->StepTo(5 * kPeriod).ok());
  EXPECT_EQ(cam.Stats()->captured(), 1u);
  // Only the owner may ask.
  EXPECT_EQ(control->GetCameraStats().status().code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(cam.Cleanup().ok());
  // The camera is free again once its owner has gone.
  EXPECT_TRUE(other.Configure().ok());
}

TEST(SimFrames, FramesAreDueAtExactStampsAndEqualRenderAtOfTheTruePose) {
  Rig rig;
  ASSERT_TRUE(rig.ready);
  hil::SpinInPlace(rig.sim.tcp_port());
  const camera::CameraSpec spec = SpecOf(rig.camera->info());
  std::vector<std::uint8_t> previous;
  for (std::int64_t k = 1; k <= 6; ++k) {
    ASSERT_EQ(rig.control->StepTo(k * kPeriod).value(), k * kPeriod);
    CameraFrame f;
    ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
    EXPECT_EQ(f.stamp_ns, k * kPeriod);
    EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(k - 1));
    EXPECT_EQ(f.format.pixel_format, PixelFormat::kRgb24);
    ASSERT_EQ(f.data.size(), 128u * 128u * 3u);
    const pb::FrameReady& meta = rig.camera->oracle_last_frame();
    EXPECT_EQ(meta.stamp_ns(), f.stamp_ns);
    // The frame was rendered from the true pose at its stamp ...
    auto truth = rig.control->TruthAt(f.stamp_ns);
    ASSERT_TRUE(truth.ok());
    const geom::SE3d pose = PoseOf(meta.camera_pose());
    EXPECT_LT((pose.translation() - truth->camera.translation()).norm(), 1e-12);
    EXPECT_LT(pose.rotation().angularDistance(truth->camera.rotation()), 1e-12);
    // ... and is bit-identical to a RenderAt of it with the same seed.
    if (k % 2 == 0) {
      auto img = rig.control->RenderAt(spec, truth->camera, meta.seed());
      ASSERT_TRUE(img.ok()) << img.status().ToString();
      std::size_t differ = 0;
      for (int y = 0; y < 128; ++y)
        differ += std::memcmp(img->row(y), f.data.data() + std::size_t{128} * 3 * y, 128 * 3) != 0;
      EXPECT_EQ(differ, 0u) << "frame " << f.sequence;
    }
    // The cart spins, so the view changes from frame to frame.
    const std::vector<std::uint8_t> now(f.data.begin(), f.data.end());
    if (!previous.empty()) {
      EXPECT_NE(now, previous);
    }
    previous = now;
    ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
  }
  // Nothing else was produced.
  auto stats = rig.camera->Stats();
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->captured(), 6u);
  EXPECT_EQ(stats->delivered(), 6u);
  CameraFrame extra;
  EXPECT_EQ(rig.camera->Dequeue(0, &extra).code(), StatusCode::kTimeout);
}

TEST(SimFrames, HoldingEverySlotDropsAndCountsFramesAndReturningThemResumes) {
  Rig rig;
  ASSERT_TRUE(rig.ready);
  std::vector<CameraFrame> held;
  for (std::int64_t k = 1; k <= 4; ++k) {
    ASSERT_TRUE(rig.control->StepTo(k * kPeriod).ok());
    CameraFrame f;
    ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
    held.push_back(f);
  }
  ASSERT_TRUE(rig.control->StepTo(7 * kPeriod).ok());  // three more due, no free slot
  auto stats = rig.camera->Stats();
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->dropped_ring_full(), 3u);
  EXPECT_EQ(stats->captured(), 7u);
  EXPECT_EQ(stats->delivered(), 4u);
  CameraFrame none;
  EXPECT_EQ(rig.camera->Dequeue(0, &none).code(), StatusCode::kTimeout);
  for (const CameraFrame& f : held) ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
  ASSERT_TRUE(rig.control->StepTo(8 * kPeriod).ok());
  CameraFrame f;
  ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
  EXPECT_EQ(f.stamp_ns, 8 * kPeriod);
  EXPECT_EQ(f.sequence, 7u);  // 4, 5 and 6 were dropped: the gap shows it
}

TEST(SimFrames, CameraStallDropAndBlackFaults) {
  Rig rig;
  ASSERT_TRUE(rig.ready);
  CameraFrame f;
  ASSERT_TRUE(rig.control->StepTo(kPeriod).ok());
  ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
  ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());

  // Stall: nothing for one second of simulator time.
  ASSERT_TRUE(rig.control->InjectFault("failure camera stall 1").ok());
  for (std::int64_t k = 2; k <= 20; ++k) ASSERT_TRUE(rig.control->StepTo(k * kPeriod).ok());
  ASSERT_TRUE(rig.camera->Stats().ok());  // every event sent so far has arrived
  EXPECT_EQ(rig.camera->Dequeue(0, &f).code(), StatusCode::kTimeout);
  EXPECT_EQ(rig.camera->Stats()->stalled(), 19u);
  ASSERT_TRUE(rig.control->StepTo(21 * kPeriod).ok());  // 1.05 s: the stall is over
  ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
  EXPECT_EQ(f.stamp_ns, 21 * kPeriod);
  EXPECT_EQ(f.sequence, 1u);  // stalled frames were never taken: no gap
  ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());

  // Drop 0.5: gaps in the sequence numbers, every one accounted for.
  ASSERT_TRUE(rig.control->InjectFault("failure camera drop 0.5").ok());
  std::vector<std::uint64_t> seqs;
  for (std::int64_t k = 22; k <= 61; ++k) {
    ASSERT_TRUE(rig.control->StepTo(k * kPeriod).ok());
    ASSERT_TRUE(rig.camera->Stats().ok());
    if (rig.camera->Dequeue(0, &f).ok()) {
      seqs.push_back(f.sequence);
      ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
    }
  }
  auto stats = rig.camera->Stats();
  ASSERT_TRUE(stats.ok());
  EXPECT_GT(stats->dropped_fault(), 8u);
  EXPECT_LT(stats->dropped_fault(), 32u);
  EXPECT_EQ(seqs.size() + stats->dropped_fault(), 40u);
  ASSERT_FALSE(seqs.empty());
  EXPECT_GT(seqs.back() - seqs.front() + 1, seqs.size());  // gaps

  // Black 1: all-zero images.
  ASSERT_TRUE(rig.control->InjectFault("failure camera ok").ok());
  ASSERT_TRUE(rig.control->InjectFault("failure camera black 1").ok());
  for (std::int64_t k = 62; k <= 63; ++k) {
    ASSERT_TRUE(rig.control->StepTo(k * kPeriod).ok());
    ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
    EXPECT_EQ(f.stamp_ns, k * kPeriod);
    EXPECT_TRUE(std::all_of(f.data.begin(), f.data.end(), [](std::uint8_t b) { return b == 0; }));
    EXPECT_TRUE(rig.camera->oracle_last_frame().black());
    ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
  }
  EXPECT_EQ(rig.camera->Stats()->black(), 2u);
}

TEST(SimFrames, MalformedReleaseFrameGetsAnErrorAndTheSimulatorGoesOn) {
  Sim sim;
  ASSERT_TRUE(sim.WaitReady());
  auto owner = SimClient::Connect(sim.sock(), "owner").value();
  auto other = SimClient::Connect(sim.sock(), "other").value();
  // Not the owner: refused.
  EXPECT_EQ(other->ReleaseFrame(0, 0).code(), StatusCode::kFailedPrecondition);
  UniqueFd ring;
  auto info = owner->OpenCamera(&ring);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_TRUE(ring.valid());
  EXPECT_EQ(info->slot_count(), 4u);
  EXPECT_EQ(other->OpenCamera(nullptr).status().code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(owner->StartCamera(pb::CAMERA_PIXEL_FORMAT_RGB24).ok());
  EXPECT_EQ(owner->ReleaseFrame(99, 0).code(), StatusCode::kInvalidArgument);  // no such slot
  EXPECT_EQ(owner->ReleaseFrame(0, 0).code(), StatusCode::kInvalidArgument);   // not lent
  ASSERT_TRUE(owner->StepTo(kPeriod).ok());
  auto events = owner->TakeEvents(std::chrono::milliseconds(0));
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 1u);
  const pb::FrameReady& f = (*events)[0].frame_ready();
  EXPECT_EQ(f.stamp_ns(), kPeriod);
  EXPECT_EQ(owner->ReleaseFrame(f.slot(), f.sequence() + 5).code(),
            StatusCode::kInvalidArgument);  // another frame's sequence
  EXPECT_TRUE(owner->ReleaseFrame(f.slot(), f.sequence()).ok());
  EXPECT_EQ(owner->ReleaseFrame(f.slot(), f.sequence()).code(), StatusCode::kInvalidArgument);
  // The simulator still serves and streams.
  ASSERT_TRUE(owner->StepTo(2 * kPeriod).ok());
  events = owner->TakeEvents(std::chrono::milliseconds(0));
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 1u);
  EXPECT_EQ((*events)[0].frame_ready().sequence(), 1u);
  EXPECT_EQ(owner->GetCameraStats()->released(), 1u);
  EXPECT_EQ(other->Now().value(), 2 * kPeriod);
}

TEST(SimFrames, RealTimeFramesLieOnTheGridInOrderAndEveryMissIsCounted) {
  Rig rig({"--camera-slots", "2"}, /*lockstep=*/false);
  ASSERT_TRUE(rig.ready);
  std::uint64_t last_sequence = 0;
  std::int64_t last_stamp = -1;
  for (int i = 0; i < 4; ++i) {
    CameraFrame f;
    ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
    EXPECT_EQ(f.stamp_ns % kPeriod, 0) << f.stamp_ns;
    EXPECT_GT(f.stamp_ns, last_stamp);
    if (i > 0) {
      EXPECT_GT(f.sequence, last_sequence);
    }
    last_stamp = f.stamp_ns;
    last_sequence = f.sequence;
    ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
  }
  auto stats = rig.camera->Stats();
  ASSERT_TRUE(stats.ok());
  // Every sequence number handed out is a delivered frame or a counted miss (one frame may be
  // being rendered right now).
  EXPECT_GE(stats->captured(), last_sequence + 1);
  const std::uint64_t accounted =
      stats->delivered() + stats->dropped_ring_full() + stats->dropped_fault() + stats->late();
  EXPECT_GE(stats->captured(), accounted);
  EXPECT_LE(stats->captured(), accounted + 1);
  ASSERT_TRUE(rig.camera->Deactivate().ok());
}

// Writes `text` to a fresh temporary file and removes it at the end of the scope.
class TempFile {
 public:
  TempFile(const std::string& stem, const std::string& text) : path_(TempPath(stem)) {
    std::ofstream(path_) << text;
  }
  ~TempFile() { std::filesystem::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// A misaligned non-telecentric paraboloid at 128 x 128 (the calibration work's kind of camera).
camera::CameraSpec NonTelecentric128() {
  return {"paraboloid_nontelecentric",
          1,
          128,
          128,
          {{"focal_radius", 62},
           {"cx", 63.8},
           {"cy", 64.3},
           {"aspect", 1.01},
           {"k1", 0.02},
           {"mirror_h", 0.0167},
           {"pinhole_distance", 0.25},
           {"tilt_x", 0.01},
           {"offset_z", 0.002}}};
}

std::size_t DifferingRows(const image::Image& img, const CameraFrame& f) {
  std::size_t differ = 0;
  for (int y = 0; y < 128; ++y)
    differ += std::memcmp(img.row(y), f.data.data() + std::size_t{128} * 3 * y, 128 * 3) != 0;
  return differ;
}

TEST(SimFrames, ACameraFileAndSensorOptionsGiveFramesEqualToRenderAtWithThem) {
  const camera::CameraSpec want = NonTelecentric128();
  TempFile file("soi-frames-cam.yaml", camera::CameraSpecToYaml(want));
  Rig rig({"--camera", file.path(), "--camera-read-noise", "0.02", "--camera-shot-noise", "0.01",
           "--camera-vignetting", "0.3", "--camera-spp", "2", "--camera-seed", "77"});
  ASSERT_TRUE(rig.ready);
  // The stream reports the true intrinsics and sensor options.
  const pb::CameraInfo& info = rig.camera->info();
  const camera::CameraSpec spec = SpecOf(info);
  EXPECT_EQ(spec.model, want.model);
  EXPECT_EQ(spec.parameters, want.parameters);
  EXPECT_EQ(info.render().samples_per_pixel(), 2);
  EXPECT_DOUBLE_EQ(info.render().read_noise(), 0.02);
  EXPECT_DOUBLE_EQ(info.render().shot_noise(), 0.01);
  EXPECT_DOUBLE_EQ(info.render().vignetting(), 0.3);
  hil::SpinInPlace(rig.sim.tcp_port());
  for (std::int64_t k = 1; k <= 3; ++k) {
    ASSERT_EQ(rig.control->StepTo(k * kPeriod).value(), k * kPeriod);
    CameraFrame f;
    ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
    const pb::FrameReady& meta = rig.camera->oracle_last_frame();
    auto truth = rig.control->TruthAt(f.stamp_ns);
    ASSERT_TRUE(truth.ok());
    pb::RenderSettings settings = info.render();
    settings.set_gain(meta.gain());
    settings.set_shutter(meta.exposure_us() / 10000.0);
    auto same = rig.control->RenderAt(spec, truth->camera, meta.seed(), settings);
    ASSERT_TRUE(same.ok()) << same.status().ToString();
    EXPECT_EQ(DifferingRows(*same, f), 0u) << "frame " << f.sequence;
    // Without the sensor options (or with another seed) the image is not the same: the options
    // reached the renderer.
    auto plain = rig.control->RenderAt(spec, truth->camera, meta.seed());
    ASSERT_TRUE(plain.ok());
    EXPECT_GT(DifferingRows(*plain, f), 64u);
    auto reseeded = rig.control->RenderAt(spec, truth->camera, meta.seed() + 1, settings);
    ASSERT_TRUE(reseeded.ok());
    EXPECT_GT(DifferingRows(*reseeded, f), 64u);
    ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
  }
}

// A short scripted run in the office: straight, then a turn in place.
constexpr const char* kOfficeScript =
    "# t x y theta_deg\n0 1.2 1.2 0\n1.0 1.6 1.2 0\n1.5 1.6 1.2 40\n";

TEST(SimFrames, RenderAheadFramesAreBitIdenticalToLiveFramesAtTheSameStamps) {
  TempFile script("soi-frames-script.txt", kOfficeScript);
  const std::vector<std::string> common = {"--script", script.path(), "--camera-read-noise",
                                           "0.01"};
  std::vector<std::string> ahead = common;
  ahead.push_back("--render-ahead");
  Rig cached(ahead);
  Rig live(common);
  ASSERT_TRUE(cached.ready);
  ASSERT_TRUE(live.ready);
  EXPECT_TRUE(cached.camera->info().render_ahead());
  EXPECT_TRUE(cached.camera->info().scripted());
  EXPECT_FALSE(live.camera->info().render_ahead());
  std::vector<std::uint8_t> previous;
  constexpr std::int64_t kFrames = 8;
  for (std::int64_t k = 1; k <= kFrames; ++k) {
    ASSERT_EQ(cached.control->StepTo(k * kPeriod).value(), k * kPeriod);
    ASSERT_EQ(live.control->StepTo(k * kPeriod).value(), k * kPeriod);
    CameraFrame a, b;
    ASSERT_TRUE(cached.camera->Dequeue(kWait, &a).ok());
    ASSERT_TRUE(live.camera->Dequeue(kWait, &b).ok());
    EXPECT_EQ(a.stamp_ns, b.stamp_ns);
    EXPECT_EQ(cached.camera->oracle_last_frame().seed(), live.camera->oracle_last_frame().seed());
    ASSERT_EQ(a.data.size(), b.data.size());
    EXPECT_EQ(std::memcmp(a.data.data(), b.data.data(), a.data.size()), 0) << "frame " << k;
    // The script moves the cart, so the frames change.
    const std::vector<std::uint8_t> now(a.data.begin(), a.data.end());
    if (!previous.empty()) {
      EXPECT_NE(now, previous);
    }
    previous = now;
    // The true pose is the script's: 0.4 m/s along +x for the first second.
    auto truth = live.control->TruthAt(a.stamp_ns);
    ASSERT_TRUE(truth.ok());
    EXPECT_NEAR(truth->cart.x, 1.2 + 0.4 * static_cast<double>(a.stamp_ns) * 1e-9, 1e-9);
    ASSERT_TRUE(cached.camera->Requeue(a.buffer_id).ok());
    ASSERT_TRUE(live.camera->Requeue(b.buffer_id).ok());
  }
  EXPECT_EQ(cached.camera->Stats()->cache_hits(), static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(live.camera->Stats()->cache_hits(), 0u);
}

TEST(SimFrames, RealTimeRenderAheadServesFramesFromTheCacheAlongTheScript) {
  TempFile script("soi-frames-rt-script.txt", kOfficeScript);
  Rig rig({"--script", script.path(), "--render-ahead", "--render-ahead-dir",
           std::filesystem::temp_directory_path().string()},
          /*lockstep=*/false);
  ASSERT_TRUE(rig.ready);
  EXPECT_TRUE(rig.camera->info().render_ahead());
  int frames = 0;
  while (frames < 6) {
    CameraFrame f;
    ASSERT_TRUE(rig.camera->Dequeue(kWait, &f).ok());
    // Each stamp lies on the grid and the pose it was rendered from is the script's.
    EXPECT_EQ(f.stamp_ns % kPeriod, 0);
    if (f.stamp_ns <= 1'000'000'000) {
      const geom::SE3d pose = PoseOf(rig.camera->oracle_last_frame().camera_pose());
      EXPECT_NEAR(pose.translation().x(), 1.2 + 0.4 * static_cast<double>(f.stamp_ns) * 1e-9, 1e-9);
    }
    ASSERT_TRUE(rig.camera->Requeue(f.buffer_id).ok());
    ++frames;
  }
  auto stats = rig.camera->Stats();
  ASSERT_TRUE(stats.ok());
  EXPECT_GE(stats->cache_hits(), 1u);
  EXPECT_LE(stats->cache_hits(), stats->delivered());
}

TEST(SimFrames, ABadScriptLineOrCameraFieldIsAnErrorNamingTheFileAndLine) {
  TempFile script("soi-frames-badscript.txt", "0 1.2 1.2 0\n1.0 1.6 oops 0\n");
  TempFile good("soi-frames-goodscript.txt", kOfficeScript);
  TempFile cam("soi-frames-badcam.yaml",
               "format_version: 1\nmodel: paraboloid\nwidth: 64\nheight: 64\n"
               "parameters: {focal_radius: 32, cx: 31.5, cy: 31.5, skew: 2}\n");
  const std::string sock = TempPath("soi-frames-bad-ctl");
  const std::pair<std::vector<std::string>, std::string> cases[] = {
      {{"--scene", "office", "--control", sock, "--script", script.path()},
       script.path() + ":2: y: expected a number, got 'oops'"},
      {{"--scene", "office", "--control", sock, "--camera", cam.path()}, cam.path() + ":5:"},
      {{"--scene", "office", "--control", sock, "--render-ahead"},
       "--render-ahead: needs --script"},
      {{"--scene", "office", "--control", sock, "--drive-ids", "1,1"}, "1 twice"},
      {{"--scene", "office", "--control", sock, "--script", good.path(), "--render-ahead",
        "--render-ahead-memory-mb", "1"},
       "render-ahead: 22 frames need 17 MiB, over the memory budget of 1 MiB"},
      {{"--scene", "office", "--control", sock, "--script", good.path(), "--start", "1,1,0"},
       "--start: not with --script"},
  };
  for (const auto& [args, expected] : cases) {
    // Through the shell, so the test reads stderr and the exit status directly.
    std::string cmd = std::string("'") + SOI_SIM_EXE + "'";
    for (const std::string& a : args) cmd += " '" + a + "'";
    cmd += " 2>&1 >/dev/null";
    FILE* out = ::popen(cmd.c_str(), "r");
    ASSERT_NE(out, nullptr);
    std::string err;
    char buf[512];
    for (std::size_t n = 0; (n = std::fread(buf, 1, sizeof buf, out)) > 0;) err.append(buf, n);
    const int status = ::pclose(out);
    EXPECT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 2) << cmd;
    EXPECT_NE(err.find(expected), std::string::npos) << "wanted '" << expected << "' in: " << err;
  }
  std::filesystem::remove(sock);
}

}  // namespace
}  // namespace soi::sim
