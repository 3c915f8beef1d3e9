// PreviewEncoder (cart/capture/preview.hpp): decodable JPEGs of the configured size reach the
// sink, the rate limit in counts of frames offered against encoded, the newest frame wins the
// mailbox, options and their errors; and the pipeline feeding it in the live (non-recording)
// and recording modes, with the recording's dataset the same as without a preview.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture_test_camera.hpp"
#include "soi/cart/capture/pipeline.hpp"
#include "soi/cart/capture/preview.hpp"
#include "soi/common/config/yaml.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/image/jpeg.hpp"

namespace soi::cart::capture {
namespace {

using testing::ScriptedCamera;
using testing::ScriptedFrame;
constexpr std::int64_t kPeriod = 33'333'333;  // a 30 Hz camera
constexpr int kCam = 96;                      // camera image side

std::unique_ptr<camera::CameraModel> TestCamera() {
  camera::CameraSpec spec{
      "paraboloid",
      1,
      kCam,
      kCam,
      {{"focal_radius", kCam / 2.0}, {"cx", (kCam - 1) / 2.0}, {"cy", (kCam - 1) / 2.0}}};
  return camera::CreateCameraModel(spec).value();
}

PreviewOptions Small() {
  PreviewOptions o;
  o.width = 64;
  o.height = 16;
  o.jpeg_quality = 90;
  o.elevation_min_deg = -60.0;
  o.elevation_max_deg = -5.0;  // inside the mirror: every pixel has a source
  return o;
}

image::Image Flat(std::uint8_t v, int side = kCam) {
  image::Image img(side, side, image::PixelFormat::kGray8);
  img.Fill(v);
  return img;
}

// Collects what the sink gets.
struct Collector {
  std::mutex mu;
  std::vector<std::shared_ptr<const std::string>> jpegs;
  PreviewSink Sink() {
    return [this](std::shared_ptr<const std::string> j) {
      std::lock_guard lock(mu);
      jpegs.push_back(std::move(j));
    };
  }
  std::size_t size() {
    std::lock_guard lock(mu);
    return jpegs.size();
  }
};

double MeanOf(const std::string& jpeg, int* w = nullptr, int* h = nullptr) {
  auto img = image::DecodeJpeg(std::span<const std::uint8_t>(
      reinterpret_cast<const std::uint8_t*>(jpeg.data()), jpeg.size()));
  EXPECT_TRUE(img.ok()) << img.status().ToString();
  if (!img.ok()) return -1;
  if (w) *w = img->width();
  if (h) *h = img->height();
  double sum = 0;
  const int ch = img->channels();
  for (int y = 0; y < img->height(); ++y)
    for (int x = 0; x < img->width() * ch; ++x) sum += img->row(y)[x];
  return sum / (img->width() * img->height() * ch);
}

TEST(PreviewEncoder, SinkReceivesDecodableJpegsOfTheConfiguredSize) {
  auto cam = TestCamera();
  Collector got;
  auto p = PreviewEncoder::Create(*cam, Small(), got.Sink());
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ((*p)->latest(), nullptr);
  const image::Image gray = Flat(120);
  image::Image rgb(kCam, kCam, image::PixelFormat::kRgb8);
  rgb.Fill(60);
  ASSERT_TRUE((*p)->Offer(gray, 0));
  (*p)->WaitIdle();
  ASSERT_TRUE((*p)->Offer(rgb, kNanosPerSecond));
  (*p)->WaitIdle();
  ASSERT_EQ(got.size(), 2u);
  int w = 0, h = 0;
  EXPECT_NEAR(MeanOf(*got.jpegs[0], &w, &h), 120, 2);
  EXPECT_EQ(w, 64);
  EXPECT_EQ(h, 16);
  EXPECT_NEAR(MeanOf(*got.jpegs[1], &w, &h), 60, 2);
  EXPECT_EQ(w, 64);
  EXPECT_EQ(h, 16);
  EXPECT_EQ((*p)->latest(), got.jpegs[1]);
  const PreviewCounters c = (*p)->counters();
  EXPECT_EQ(c.offered, 2u);
  EXPECT_EQ(c.encoded, 2u);
  EXPECT_EQ(c.errors, 0u);
  EXPECT_GT(c.bytes, 0u);
  EXPECT_GT(c.encode_ms_last, 0.0);
}

TEST(PreviewEncoder, RateLimitTakesOneFrameInSixFromA30HzCameraAt5Hz) {
  auto cam = TestCamera();
  Collector got;
  PreviewOptions o = Small();
  o.hz = 5;
  auto p = PreviewEncoder::Create(*cam, o, got.Sink());
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  const image::Image gray = Flat(90);
  int taken = 0;
  for (int k = 0; k < 90; ++k) {  // 3 s of camera time
    if ((*p)->Offer(gray, k * kPeriod)) {
      ++taken;
      (*p)->WaitIdle();
    }
  }
  EXPECT_EQ(taken, 15);
  const PreviewCounters c = (*p)->counters();
  EXPECT_EQ(c.offered, 90u);
  EXPECT_EQ(c.skipped_rate, 75u);
  EXPECT_EQ(c.replaced, 0u);
  EXPECT_EQ(c.encoded, 15u);
  EXPECT_EQ(c.skipped(), 75u);
  EXPECT_EQ(got.size(), 15u);

  // A pause in the stamps restarts the schedule instead of letting a burst through.
  EXPECT_TRUE((*p)->Offer(gray, 100 * kNanosPerSecond));
  EXPECT_FALSE((*p)->Offer(gray, 100 * kNanosPerSecond + kPeriod));
}

TEST(PreviewEncoder, TheNewestFrameWinsAndTheCallerNeverWaits) {
  auto cam = TestCamera();
  std::mutex mu;
  std::condition_variable cv;
  bool in_sink = false, release = false;
  std::vector<double> means;
  auto sink = [&](const std::shared_ptr<const std::string>& j) {
    const double m = MeanOf(*j);
    std::unique_lock lock(mu);
    means.push_back(m);
    in_sink = true;
    cv.notify_all();
    cv.wait(lock, [&] { return release; });
  };
  auto p = PreviewEncoder::Create(*cam, Small(), sink);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ASSERT_TRUE((*p)->Offer(Flat(40), 0));
  {
    std::unique_lock lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return in_sink; }));
  }
  // The preview thread is stuck in the sink: these return at once, each replacing the last.
  EXPECT_TRUE((*p)->Offer(Flat(100), kNanosPerSecond));
  EXPECT_TRUE((*p)->Offer(Flat(160), 2 * kNanosPerSecond));
  EXPECT_TRUE((*p)->Offer(Flat(220), 3 * kNanosPerSecond));
  {
    std::lock_guard lock(mu);
    release = true;
  }
  cv.notify_all();
  (*p)->WaitIdle();
  const PreviewCounters c = (*p)->counters();
  EXPECT_EQ(c.offered, 4u);
  EXPECT_EQ(c.replaced, 2u);
  EXPECT_EQ(c.encoded, 2u);
  std::lock_guard lock(mu);
  ASSERT_EQ(means.size(), 2u);
  EXPECT_NEAR(means[0], 40, 2);
  EXPECT_NEAR(means[1], 220, 2);  // the newest, not 100 or 160
}

TEST(PreviewEncoder, FramesOfAnotherSizeAreCountedAsErrorsAndSinkCanChange) {
  auto cam = TestCamera();
  auto p = PreviewEncoder::Create(*cam, Small());
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE((*p)->Offer(Flat(10, kCam / 2), 0));
  EXPECT_EQ((*p)->counters().errors, 1u);
  // No sink: the JPEG is still made and kept as latest(); a sink set later gets the next one.
  ASSERT_TRUE((*p)->Offer(Flat(10), 0));
  (*p)->WaitIdle();
  EXPECT_NE((*p)->latest(), nullptr);
  Collector got;
  (*p)->SetSink(got.Sink());
  ASSERT_TRUE((*p)->Offer(Flat(10), kNanosPerSecond));
  (*p)->WaitIdle();
  EXPECT_EQ(got.size(), 1u);
  (*p)->Stop();
  (*p)->Stop();
  EXPECT_FALSE((*p)->Offer(Flat(10), 5 * kNanosPerSecond));
}

TEST(PreviewOptionsTest, ParseReadsEveryFieldAndNamesBadOnes) {
  auto doc = config::Document::LoadString(
      "enabled: false\nhz: 2.5\nwidth: 512\nheight: 128\njpeg_quality: 60\n"
      "elevation_min_deg: -20\nelevation_max_deg: 10\n",
      "preview.yaml");
  ASSERT_TRUE(doc.ok());
  const PreviewOptions o = ParsePreviewOptions(doc->root());
  ASSERT_TRUE(doc->status().ok()) << doc->status().ToString();
  EXPECT_FALSE(o.enabled);
  EXPECT_EQ(o.hz, 2.5);
  EXPECT_EQ(o.width, 512);
  EXPECT_EQ(o.height, 128);
  EXPECT_EQ(o.jpeg_quality, 60);
  EXPECT_EQ(o.elevation_min_deg, -20.0);
  EXPECT_EQ(o.elevation_max_deg, 10.0);
  EXPECT_TRUE(o.Validate().ok());

  const PreviewOptions d = ParsePreviewOptions(config::Node());
  EXPECT_TRUE(d.enabled);
  EXPECT_EQ(d.hz, 5.0);
  EXPECT_EQ(d.width, 1024);
  EXPECT_EQ(d.height, 256);
  EXPECT_EQ(d.jpeg_quality, 70);
  EXPECT_FALSE(d.elevation_min_deg.has_value());

  auto expect_error = [](const std::string& text, const std::string& field, int line) {
    auto bad = config::Document::LoadString(text, "preview.yaml");
    ASSERT_TRUE(bad.ok());
    (void)ParsePreviewOptions(bad->root());
    const std::string msg = bad->status().message();
    EXPECT_NE(msg.find(field), std::string::npos) << text << ": " << msg;
    EXPECT_NE(msg.find("preview.yaml:" + std::to_string(line)), std::string::npos)
        << text << ": " << msg;
  };
  expect_error("hz: 0\n", "hz", 1);
  expect_error("width: 64\nhz: 90\n", "hz", 2);
  expect_error("width: 4\n", "width", 1);
  expect_error("height: 100000\n", "height", 1);
  expect_error("jpeg_quality: 0\n", "jpeg_quality", 1);
  expect_error("elevation_min_deg: -20\n", "elevation_max_deg", 1);
  expect_error("elevation_min_deg: 20\nelevation_max_deg: 10\n", "elevation_min_deg", 1);
  expect_error("hz: 5\nwidht: 10\n", "width", 2);  // did-you-mean

  PreviewOptions v;
  v.hz = -1;
  EXPECT_NE(v.Validate().message().find("preview.hz"), std::string::npos);
  v = {};
  v.elevation_max_deg = 3;
  EXPECT_NE(v.Validate().message().find("elevation_min_deg"), std::string::npos);
  auto cam = TestCamera();
  v = {};
  v.enabled = false;
  EXPECT_FALSE(PreviewEncoder::Create(*cam, v).ok());
}

// ------------------------------------------------ the pipeline feeding the preview

std::vector<ScriptedFrame> GrayFrames(int n) {
  std::vector<ScriptedFrame> frames;
  for (int k = 0; k < n; ++k) {
    ScriptedFrame f;
    f.sequence = static_cast<std::uint64_t>(k);
    f.stamp_ns = k * kPeriod;
    f.format = {kCam, kCam, hal::PixelFormat::kGray8, 30.0};
    f.bytes.assign(static_cast<std::size_t>(kCam * kCam), static_cast<std::uint8_t>(30 + k % 200));
    frames.push_back(std::move(f));
  }
  return frames;
}

class CountingAnalyzer : public FrameAnalyzer {
 public:
  Status Analyze(const FrameView&, FrameAnnotations*) override {
    calls.fetch_add(1);
    return Status::Ok();
  }
  std::atomic<int> calls{0};
};

CaptureOptions Roomy() {
  CaptureOptions o;
  o.queue_capacity = 256;
  o.disk_reserve_bytes = 0;
  return o;
}

void WaitDequeued(ScriptedCamera& cam, std::size_t n) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (cam.dequeued() < n && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

TEST(CapturePipelinePreview, LiveModeAnalyzesAndPreviewsWithoutADataset) {
  constexpr int kFrames = 60;  // 2 s of camera time: 10 preview frames at 5 Hz
  ScriptedCamera camera(GrayFrames(kFrames));
  ASSERT_TRUE(camera.Configure().ok());
  ASSERT_TRUE(camera.Activate().ok());
  auto cam = TestCamera();
  Collector got;
  auto preview = PreviewEncoder::Create(*cam, Small(), got.Sink());
  ASSERT_TRUE(preview.ok());
  CountingAnalyzer analyzer;
  PipelineDeps deps;
  deps.camera = &camera;
  deps.analyzer = &analyzer;
  deps.preview = preview->get();
  deps.free_space = [](const std::filesystem::path&) -> Result<std::uint64_t> {
    ADD_FAILURE() << "the live mode checked the disk";
    return std::uint64_t{0};
  };
  hal::FrameFormat fmt{kCam, kCam, hal::PixelFormat::kGray8, 30.0};
  auto p = CapturePipeline::StartLive(fmt, Roomy(), deps);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_FALSE((*p)->recording());
  EXPECT_TRUE((*p)->dir().empty());
  WaitDequeued(camera, kFrames);
  ASSERT_TRUE((*p)->Stop().ok());
  (*preview)->WaitIdle();
  const CaptureCounters c = (*p)->counters();
  EXPECT_EQ(c.captured, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(c.captured, c.not_recorded + c.dropped_total());
  EXPECT_EQ(c.written, 0u);
  EXPECT_EQ(c.encoded, 0u);
  EXPECT_EQ(c.disk_checks, 0u);
  EXPECT_EQ(c.analyzed, c.not_recorded);
  EXPECT_EQ(static_cast<std::uint64_t>(analyzer.calls.load()), c.analyzed);
  const PreviewCounters pc = (*preview)->counters();
  EXPECT_EQ(pc.offered, c.analyzed);
  EXPECT_EQ(pc.encoded + pc.replaced, 10u);  // stamps 0 .. 1.97 s at 5 Hz
  ASSERT_GE(got.size(), 1u);
  int w = 0, h = 0;
  EXPECT_GE(MeanOf(*got.jpegs.back(), &w, &h), 0);
  EXPECT_EQ(w, 64);
  EXPECT_EQ(h, 16);
}

// Reads every frame of a dataset back as (frame number, mean gray level).
std::vector<std::pair<std::uint64_t, int>> ReadBack(const std::filesystem::path& dir) {
  std::vector<std::pair<std::uint64_t, int>> out;
  auto reader = dataset::DatasetReader::Open(dir);
  EXPECT_TRUE(reader.ok()) << reader.status().ToString();
  if (!reader.ok()) return out;
  for (std::size_t k = 0; k < (*reader)->frame_count(); ++k) {
    auto bytes = (*reader)->ReadFrame(k);
    EXPECT_TRUE(bytes.ok());
    if (!bytes.ok()) continue;
    auto img = image::DecodeJpeg(*bytes);
    EXPECT_TRUE(img.ok());
    if (!img.ok()) continue;
    out.emplace_back((*reader)->record(k).frame_number, img->row(kCam / 2)[kCam / 2]);
  }
  return out;
}

TEST(CapturePipelinePreview, RecordingWithAPreviewWritesTheSameFrames) {
  constexpr int kFrames = 60;
  const auto base = std::filesystem::temp_directory_path() /
                    ("soi-capture-preview-" + std::to_string(::getpid()));
  std::vector<std::pair<std::uint64_t, int>> frames[2];
  PreviewCounters pc;
  Collector got;
  for (int with = 0; with < 2; ++with) {
    const auto dir = base / (with ? "with" : "without");
    std::filesystem::remove_all(dir);
    ScriptedCamera camera(GrayFrames(kFrames));
    ASSERT_TRUE(camera.Configure().ok());
    ASSERT_TRUE(camera.Activate().ok());
    auto cam = TestCamera();
    auto preview = PreviewEncoder::Create(*cam, Small(), got.Sink());
    ASSERT_TRUE(preview.ok());
    PipelineDeps deps;
    deps.camera = &camera;
    if (with) deps.preview = preview->get();
    hal::FrameFormat fmt{kCam, kCam, hal::PixelFormat::kGray8, 30.0};
    auto p = CapturePipeline::Start(dir, {}, fmt, Roomy(), deps);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    EXPECT_TRUE((*p)->recording());
    WaitDequeued(camera, kFrames);
    ASSERT_TRUE((*p)->Stop().ok());
    (*preview)->WaitIdle();
    const CaptureCounters c = (*p)->counters();
    EXPECT_EQ(c.written, static_cast<std::uint64_t>(kFrames)) << "with preview: " << with;
    EXPECT_EQ(c.not_recorded, 0u);
    frames[with] = ReadBack(dir);
    if (with) pc = (*preview)->counters();
  }
  std::filesystem::remove_all(base);
  EXPECT_EQ(frames[0].size(), static_cast<std::size_t>(kFrames));
  EXPECT_EQ(frames[0], frames[1]);
  EXPECT_EQ(pc.offered, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(pc.encoded + pc.replaced, 10u);  // stamps 0 .. 1.97 s at 5 Hz
  EXPECT_GE(got.size(), 1u);
}

}  // namespace
}  // namespace soi::cart::capture
