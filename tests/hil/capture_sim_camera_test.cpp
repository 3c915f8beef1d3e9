// The capture pipeline on the cart's real `sim` camera backend (SimCameraSource) against soi-sim
// as a child process in lockstep: a few hundred 256 x 256 frames into a dataset that common's
// dataset check passes, every frame accounted for, stamps and sequence numbers as rendered.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "lockstep_camera.hpp"
#include "soi/cart/backends/sim/sim_camera_source.hpp"
#include "soi/cart/capture/pipeline.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::cart::capture {
namespace {

constexpr std::int64_t kPeriod = sim::hil::kLockstepCameraPeriodNs;
constexpr int kFrames = 300;

TEST(CaptureSim, SimCameraFramesReachTheDatasetInOrderAndCheckClean) {
  const std::filesystem::path dir = sim::hil::TempPath("soi-capture-dataset");
  sim::hil::LockstepCamera sim;
  ASSERT_NO_FATAL_FAILURE(sim.Start("soi-capture", hal::PixelFormat::kRgb24));
  ASSERT_EQ(sim.format.width, 256);
  sim::SimCameraSource& camera = *sim.camera;
  std::unique_ptr<sim::SimClient>* control = &sim.control;
  const hal::FrameFormat* format = &sim.format;

  PipelineDeps deps;
  deps.camera = &camera;
  CaptureOptions opt;
  opt.disk_reserve_bytes = 16u << 20;
  opt.durability.every_frames = 10;
  dataset::Metadata meta;
  meta.software_version = "capture-hil";
  auto pipeline = CapturePipeline::Start(dir, meta, *format, opt, deps);
  ASSERT_TRUE(pipeline.ok()) << pipeline.status().ToString();
  for (int k = 1; k <= kFrames; ++k) {
    ASSERT_TRUE((*control)->StepTo(k * kPeriod).ok());
    // Lockstep: wait (in real time) until the capture thread has taken the frame.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while ((*pipeline)->counters().captured < static_cast<std::uint64_t>(k) &&
           std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    ASSERT_GE((*pipeline)->counters().captured, static_cast<std::uint64_t>(k)) << "frame " << k;
  }
  ASSERT_TRUE((*pipeline)->Stop().ok());
  const CaptureCounters c = (*pipeline)->counters();
  EXPECT_EQ(c.captured, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(c.written + c.dropped_total(), c.captured);
  EXPECT_EQ(c.drops(DropReason::kCameraGap), 0u);
  EXPECT_EQ(c.committed, c.written);
  EXPECT_EQ(c.written, static_cast<std::uint64_t>(kFrames));  // 20 fps of 256^2 is easy
  ASSERT_TRUE(camera.Deactivate().ok());
  ASSERT_TRUE(camera.Cleanup().ok());

  auto check = dataset::CheckDataset(dir);
  ASSERT_TRUE(check.ok()) << check.status().ToString();
  EXPECT_TRUE(check->issues.empty());
  EXPECT_EQ(check->frames_ok, c.written);
  auto reader = dataset::DatasetReader::Open(dir);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->metadata().software_version, "capture-hil");
  for (std::size_t k = 0; k < (*reader)->frame_count(); ++k) {
    EXPECT_EQ((*reader)->record(k).frame_number, k);
    EXPECT_EQ((*reader)->record(k).capture_time_ns, static_cast<std::int64_t>(k + 1) * kPeriod);
  }
  std::filesystem::remove_all(dir);
  std::filesystem::remove(sim.socket);
}

}  // namespace
}  // namespace soi::cart::capture
