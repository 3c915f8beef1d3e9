// The live preview on the cart's real `sim` camera backend (SimCameraSource) against soi-sim in
// lockstep, as the daemon runs it: the pipeline's live (non-recording) mode, then the
// recording mode on the same active camera, both feeding one PreviewEncoder whose sink lives in
// this process. Decodable JPEGs of the configured size arrive in both modes; the recording
// writes every frame it captured, in order, into a dataset that checks clean; the live mode
// writes nothing.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../../hil/lockstep_camera.hpp"
#include "soi/cart/backends/sim/sim_camera_source.hpp"
#include "soi/cart/capture/pipeline.hpp"
#include "soi/cart/capture/preview.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/hw_sim/sim_client.hpp"

namespace soi::cart::capture {
namespace {

constexpr std::int64_t kPeriod = sim::hil::kLockstepCameraPeriodNs;
constexpr int kFrames = 60;  // per mode: 3 s of simulator time

struct Jpegs {
  std::mutex mu;
  std::vector<std::shared_ptr<const std::string>> got;
  std::size_t size() {
    std::lock_guard lock(mu);
    return got.size();
  }
};

// Steps the simulator frame by frame until the pipeline has captured `n` more frames.
void StepFrames(sim::SimClient& control, CapturePipeline& p, int first, int n) {
  for (int k = first; k < first + n; ++k) {
    ASSERT_TRUE(control.StepTo(k * kPeriod).ok());
    const std::uint64_t want = static_cast<std::uint64_t>(k - first + 1);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (p.counters().captured < want && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    ASSERT_GE(p.counters().captured, want) << "frame " << k;
  }
}

void ExpectDecodable(Jpegs& jpegs, std::size_t from, int w, int h) {
  std::lock_guard lock(jpegs.mu);
  ASSERT_GT(jpegs.got.size(), from);
  for (std::size_t i = from; i < jpegs.got.size(); ++i) {
    const std::string& j = *jpegs.got[i];
    auto header = image::ProbeJpeg(
        std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(j.data()), j.size()));
    ASSERT_TRUE(header.ok()) << header.status().ToString();
    auto img = image::DecodeJpeg(
        std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(j.data()), j.size()));
    ASSERT_TRUE(img.ok()) << img.status().ToString();
    EXPECT_EQ(img->width(), w);
    EXPECT_EQ(img->height(), h);
  }
}

TEST(CapturePreviewSim, LiveThenRecordingBothPreviewAndTheDatasetHasEveryFrame) {
  const std::filesystem::path dir = sim::hil::TempPath("soi-preview-dataset");
  sim::hil::LockstepCamera sim;
  ASSERT_NO_FATAL_FAILURE(sim.Start("soi-preview", hal::PixelFormat::kGray8));
  sim::SimCameraSource& camera = *sim.camera;
  std::unique_ptr<sim::SimClient>* control = &sim.control;
  const hal::FrameFormat* format = &sim.format;

  // The camera model as the daemon makes it: from what the simulated camera reports.
  camera::CameraSpec spec;
  spec.model = camera.info().model();
  spec.width = camera.info().width();
  spec.height = camera.info().height();
  for (const auto& [k, v] : camera.info().parameters()) spec.parameters[k] = v;
  auto model = camera::CreateCameraModel(spec);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  Jpegs jpegs;
  PreviewOptions po;
  po.width = 320;
  po.height = 80;
  po.hz = 5;
  auto preview = PreviewEncoder::Create(**model, po, [&](std::shared_ptr<const std::string> j) {
    std::lock_guard lock(jpegs.mu);
    jpegs.got.push_back(std::move(j));
  });
  ASSERT_TRUE(preview.ok()) << preview.status().ToString();

  PipelineDeps deps;
  deps.camera = &camera;
  deps.preview = preview->get();
  CaptureOptions opt;
  opt.disk_reserve_bytes = 16u << 20;

  // The live mode: no dataset, every frame analyzed and offered.
  {
    auto live = CapturePipeline::StartLive(*format, opt, deps);
    ASSERT_TRUE(live.ok()) << live.status().ToString();
    ASSERT_NO_FATAL_FAILURE(StepFrames(**control, **live, 1, kFrames));
    ASSERT_TRUE((*live)->Stop().ok());
    const CaptureCounters c = (*live)->counters();
    EXPECT_EQ(c.captured, static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(c.not_recorded + c.dropped_total(), c.captured);
    EXPECT_EQ(c.written, 0u);
  }
  (*preview)->WaitIdle();
  const std::size_t live_jpegs = jpegs.size();
  EXPECT_GE(live_jpegs, 1u);
  ASSERT_NO_FATAL_FAILURE(ExpectDecodable(jpegs, 0, 320, 80));
  EXPECT_FALSE(std::filesystem::exists(dir));

  // The recording mode on the same active camera (as a run's start does in the daemon).
  dataset::Metadata meta;
  meta.software_version = "preview-hil";
  auto rec = CapturePipeline::Start(dir, meta, *format, opt, deps);
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  ASSERT_NO_FATAL_FAILURE(StepFrames(**control, **rec, kFrames + 1, kFrames));
  ASSERT_TRUE((*rec)->Stop().ok());
  const CaptureCounters c = (*rec)->counters();
  (*preview)->WaitIdle();
  EXPECT_EQ(c.captured, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(c.written, c.captured);  // 20 fps of 256^2 with a preview is easy
  EXPECT_EQ(c.dropped_total(), 0u);
  EXPECT_GT(jpegs.size(), live_jpegs);
  ASSERT_NO_FATAL_FAILURE(ExpectDecodable(jpegs, live_jpegs, 320, 80));
  const PreviewCounters pc = (*preview)->counters();
  EXPECT_EQ(pc.offered, 2u * kFrames);
  EXPECT_EQ(pc.errors, 0u);
  // 6 s of frames at 20 Hz, taken at 5 Hz.
  EXPECT_EQ(pc.encoded + pc.replaced, 30u);
  ASSERT_TRUE(camera.Deactivate().ok());
  ASSERT_TRUE(camera.Cleanup().ok());

  auto check = dataset::CheckDataset(dir);
  ASSERT_TRUE(check.ok()) << check.status().ToString();
  EXPECT_TRUE(check->issues.empty());
  EXPECT_EQ(check->frames_ok, c.written);
  auto reader = dataset::DatasetReader::Open(dir);
  ASSERT_TRUE(reader.ok());
  ASSERT_EQ((*reader)->frame_count(), static_cast<std::size_t>(kFrames));
  for (std::size_t k = 1; k < (*reader)->frame_count(); ++k)
    EXPECT_EQ((*reader)->record(k).frame_number, (*reader)->record(k - 1).frame_number + 1);
  EXPECT_EQ((*reader)->record(0).capture_time_ns, (kFrames + 1) * kPeriod);
  std::filesystem::remove_all(dir);
  std::filesystem::remove(sim.socket);
}

}  // namespace
}  // namespace soi::cart::capture
