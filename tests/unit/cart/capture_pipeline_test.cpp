// The capture pipeline with a scripted camera: every frame's fate accounted, order kept, frames
// and records read back, formats (GRAY8, RGB24, YUYV, MJPEG stored as is), back-pressure drops
// that never block the camera, the disk reserve stop, a real EFBIG from the kernel, options.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture_test_camera.hpp"
#include "soi/cart/capture/pipeline.hpp"
#include "soi/common/config/yaml.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/image/jpeg.hpp"

namespace soi::cart::capture {
namespace {

using testing::ScriptedCamera;
using testing::ScriptedFrame;
constexpr std::int64_t kPeriod = 33'333'333;

class TempDir {
 public:
  TempDir() {
    static int n = 0;
    path_ = std::filesystem::temp_directory_path() /
            ("soi-capture-" + std::to_string(getpid()) + "-" + std::to_string(++n));
    std::filesystem::remove_all(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

std::uint8_t Shade(std::uint64_t seq) {
  return static_cast<std::uint8_t>(20 + (seq * 37) % 200);
}

// Frames whose pixels are a flat shade of their sequence number, so a decoded frame says which
// it is.
std::vector<ScriptedFrame> FlatFrames(int n, hal::PixelFormat pf, int w = 64, int h = 48,
                                      std::uint64_t first = 0) {
  std::vector<ScriptedFrame> frames;
  for (int k = 0; k < n; ++k) {
    ScriptedFrame f;
    f.sequence = first + static_cast<std::uint64_t>(k);
    f.stamp_ns = static_cast<std::int64_t>(f.sequence) * kPeriod;
    f.format = {w, h, pf, 30.0};
    const std::uint8_t v = Shade(f.sequence);
    const std::size_t px = static_cast<std::size_t>(w * h);
    switch (pf) {
      case hal::PixelFormat::kGray8: f.bytes.assign(px, v); break;
      case hal::PixelFormat::kRgb24: f.bytes.assign(px * 3, v); break;
      case hal::PixelFormat::kYuyv:
        f.bytes.resize(px * 2);
        for (std::size_t i = 0; i < px; ++i) {
          f.bytes[2 * i] = v;        // Y
          f.bytes[2 * i + 1] = 128;  // U / V: no colour
        }
        break;
      case hal::PixelFormat::kMjpeg: {
        image::Image img(w, h, image::PixelFormat::kRgb8);  // flat: encodes near-losslessly
        img.Fill(v);
        f.bytes = image::EncodeJpeg(img).value();
        break;
      }
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

// Reports one detection whose tag id is the frame's sequence and the mean gray level as its
// decision margin, and a pose at x = sequence.
class EchoAnalyzer : public FrameAnalyzer {
 public:
  Status Analyze(const FrameView& frame, FrameAnnotations* out) override {
    double sum = 0;
    for (int y = 0; y < frame.gray.height; ++y)
      for (int x = 0; x < frame.gray.width; ++x) sum += frame.gray.row(y)[x];
    dataset::FiducialDetection d;
    d.tag_id = static_cast<std::uint32_t>(frame.sequence);
    d.decision_margin = static_cast<float>(sum / (frame.gray.width * frame.gray.height));
    out->detections.push_back(d);
    out->has_pose = true;
    out->position = {static_cast<double>(frame.sequence), 0, 1.5};
    calls.fetch_add(1);
    return Status::Ok();
  }
  std::atomic<int> calls{0};
};

class CountingPoses : public PoseProvider {
 public:
  bool At(std::int64_t stamp_ns, PoseSample* out) override {
    out->encoder_left = stamp_ns / kPeriod * 10;
    out->encoder_right = -out->encoder_left;
    out->odom_x = static_cast<double>(stamp_ns) * 1e-9;
    return true;
  }
};

CaptureOptions Roomy() {
  CaptureOptions o;
  o.queue_capacity = 256;  // enough that nothing can drop
  o.disk_reserve_bytes = 0;
  return o;
}

void ExpectAccounted(const CaptureCounters& c) {
  EXPECT_EQ(c.captured, c.written + c.dropped_total())
      << "written " << c.written << ", dropped " << c.dropped_total();
}

struct Run {
  std::unique_ptr<CapturePipeline> pipeline;
  CaptureCounters counters;
};

// Starts a pipeline, waits until the camera has handed out every frame (or `until` is true),
// then stops it.
CaptureCounters CaptureAll(ScriptedCamera& cam, std::size_t frames, const TempDir& dir,
                           const hal::FrameFormat& fmt, const CaptureOptions& opt,
                           PipelineDeps deps, Status* stop_status = nullptr,
                           StopInfo* info = nullptr) {
  EXPECT_TRUE(cam.Configure().ok());
  EXPECT_TRUE(cam.Activate().ok());
  deps.camera = &cam;
  auto p = CapturePipeline::Start(dir.path(), {}, fmt, opt, std::move(deps));
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  if (!p.ok()) return {};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (cam.dequeued() < frames && (*p)->stop_info().reason == StopReason::kNone &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const Status st = (*p)->Stop();
  if (stop_status) *stop_status = st;
  if (info) *info = (*p)->stop_info();
  return (*p)->counters();
}

TEST(CapturePipeline, EveryFrameIsWrittenInOrderAndReadsBackWithItsRecord) {
  TempDir dir;
  ScriptedCamera cam(FlatFrames(60, hal::PixelFormat::kGray8));
  EchoAnalyzer analyzer;
  CountingPoses poses;
  PipelineDeps deps;
  deps.analyzer = &analyzer;
  deps.poses = &poses;
  Status st;
  const CaptureCounters c =
      CaptureAll(cam, 60, dir, {64, 48, hal::PixelFormat::kGray8, 30}, Roomy(), deps, &st);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(c.captured, 60u);
  EXPECT_EQ(c.analyzed, 60u);
  EXPECT_EQ(c.encoded, 60u);
  EXPECT_EQ(c.written, 60u);
  EXPECT_EQ(c.committed, 60u);
  EXPECT_EQ(c.dropped_total(), 0u);
  EXPECT_GT(c.bytes_written, 0u);
  EXPECT_EQ(c.buffer_growths, 0u);  // slots were sized at Start
  ExpectAccounted(c);
  EXPECT_EQ(cam.max_lent(), 1);  // each camera buffer is given back before the next Dequeue

  auto reader = dataset::DatasetReader::Open(dir.path());
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  ASSERT_EQ((*reader)->frame_count(), 60u);
  for (std::size_t k = 0; k < 60; ++k) {
    const dataset::FrameRecord& r = (*reader)->record(k);
    EXPECT_EQ(r.frame_number, k);
    EXPECT_EQ(r.capture_time_ns, static_cast<std::int64_t>(k) * kPeriod);
    EXPECT_EQ(r.encoder_left, static_cast<std::int64_t>(k) * 10);
    EXPECT_EQ(r.encoder_right, -static_cast<std::int64_t>(k) * 10);
    EXPECT_EQ(r.position[0], static_cast<double>(k));
    EXPECT_EQ(r.flags & dataset::kFlagPoseInvalid, 0u);
    EXPECT_EQ(r.flags & dataset::kFlagDroppedPredecessor, 0u);
    ASSERT_EQ(r.detections.size(), 1u);
    EXPECT_EQ(r.detections[0].tag_id, k);
    EXPECT_NEAR(r.detections[0].decision_margin, Shade(k), 1e-3);
    auto bytes = (*reader)->ReadFrame(k);
    ASSERT_TRUE(bytes.ok());
    auto img = image::DecodeJpeg(*bytes);
    ASSERT_TRUE(img.ok());
    EXPECT_EQ(img->width(), 64);
    EXPECT_NEAR(img->row(20)[30], Shade(k), 2) << "frame " << k;
  }
  auto check = dataset::CheckDataset(dir.path());
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->issues.empty());
  EXPECT_EQ(check->frames_ok, 60u);
}

TEST(CapturePipeline, RgbAndYuyvAreConvertedToGrayForTheAnalyzerAndEncoded) {
  for (const hal::PixelFormat pf : {hal::PixelFormat::kRgb24, hal::PixelFormat::kYuyv}) {
    TempDir dir;
    ScriptedCamera cam(FlatFrames(20, pf));
    EchoAnalyzer analyzer;
    PipelineDeps deps;
    deps.analyzer = &analyzer;
    const CaptureCounters c = CaptureAll(cam, 20, dir, {64, 48, pf, 30}, Roomy(), deps);
    EXPECT_EQ(c.written, 20u) << hal::PixelFormatName(pf);
    auto reader = dataset::DatasetReader::Open(dir.path());
    ASSERT_TRUE(reader.ok());
    ASSERT_EQ((*reader)->frame_count(), 20u);
    for (std::size_t k = 0; k < 20; ++k) {
      EXPECT_NEAR((*reader)->record(k).detections.at(0).decision_margin, Shade(k), 1.01)
          << hal::PixelFormatName(pf) << " frame " << k;
      auto img = image::DecodeJpeg((*reader)->ReadFrame(k).value());
      ASSERT_TRUE(img.ok());
      EXPECT_EQ(img->format(), image::PixelFormat::kRgb8);
      // YUYV is limited-range video (Y 16..235), RGB is full range.
      const double want =
          pf == hal::PixelFormat::kYuyv ? (Shade(k) - 16) * 255.0 / 219.0 : Shade(k);
      EXPECT_NEAR(img->row(10)[30], want, 3);
    }
  }
}

TEST(CapturePipeline, MjpegIsStoredAsItCameAndBadJpegIsDroppedAndCounted) {
  TempDir dir;
  std::vector<ScriptedFrame> frames = FlatFrames(12, hal::PixelFormat::kMjpeg);
  const std::vector<ScriptedFrame> original = frames;
  frames[5].bytes.assign(300, 0x5a);  // not a JPEG
  ScriptedCamera cam(frames);
  EchoAnalyzer analyzer;
  PipelineDeps deps;
  deps.analyzer = &analyzer;
  const CaptureCounters c =
      CaptureAll(cam, 12, dir, {64, 48, hal::PixelFormat::kMjpeg, 30}, Roomy(), deps);
  EXPECT_EQ(c.captured, 12u);
  EXPECT_EQ(c.written, 11u);
  EXPECT_EQ(c.drops(DropReason::kBadFrame), 1u);
  EXPECT_EQ(c.passed_through, 12u);
  ExpectAccounted(c);
  auto reader = dataset::DatasetReader::Open(dir.path());
  ASSERT_TRUE(reader.ok());
  ASSERT_EQ((*reader)->frame_count(), 11u);
  for (std::size_t k = 0; k < 11; ++k) {
    const std::uint64_t seq = (*reader)->record(k).frame_number;
    EXPECT_EQ((*reader)->ReadFrame(k).value(), original[seq].bytes) << "frame " << seq;
    EXPECT_NEAR((*reader)->record(k).detections.at(0).decision_margin, Shade(seq), 2.0);
  }
  // The frame after the bad one says a predecessor is missing.
  EXPECT_EQ((*reader)->record(5).frame_number, 6u);
  EXPECT_NE((*reader)->record(5).flags & dataset::kFlagDroppedPredecessor, 0u);
}

TEST(CapturePipeline, CameraSequenceGapsAreCountedAndFlagged) {
  TempDir dir;
  std::vector<ScriptedFrame> frames = FlatFrames(10, hal::PixelFormat::kGray8);
  std::vector<ScriptedFrame> more = FlatFrames(10, hal::PixelFormat::kGray8, 64, 48, 13);
  frames.insert(frames.end(), more.begin(), more.end());
  ScriptedCamera cam(frames);
  const CaptureCounters c =
      CaptureAll(cam, 20, dir, {64, 48, hal::PixelFormat::kGray8, 30}, Roomy(), {});
  EXPECT_EQ(c.captured, 20u);
  EXPECT_EQ(c.written, 20u);
  EXPECT_EQ(c.drops(DropReason::kCameraGap), 3u);
  ExpectAccounted(c);
  auto reader = dataset::DatasetReader::Open(dir.path());
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->record(10).frame_number, 13u);
  EXPECT_NE((*reader)->record(10).flags & dataset::kFlagDroppedPredecessor, 0u);
  // No analyzer and no pose provider: the pose is flagged invalid.
  EXPECT_NE((*reader)->record(0).flags & dataset::kFlagPoseInvalid, 0u);
}

TEST(CapturePipeline, WrongSizedFramesAreDroppedAsBad) {
  TempDir dir;
  std::vector<ScriptedFrame> frames = FlatFrames(6, hal::PixelFormat::kGray8);
  frames[2].bytes.resize(100);
  ScriptedCamera cam(frames);
  const CaptureCounters c =
      CaptureAll(cam, 6, dir, {64, 48, hal::PixelFormat::kGray8, 30}, Roomy(), {});
  EXPECT_EQ(c.drops(DropReason::kBadFrame), 1u);
  EXPECT_EQ(c.written, 5u);
  ExpectAccounted(c);
}

// What a broken driver or sensor delivers with the right byte count: the bytes under another
// geometry, and a stamp from a clock that jumped back. Both are dropped whole, the rest kept.
TEST(CapturePipeline, FramesOfAnotherGeometryOrStampedBackwardsAreDroppedAsBad) {
  TempDir dir;
  std::vector<ScriptedFrame> frames = FlatFrames(8, hal::PixelFormat::kGray8);
  frames[2].format.width = 32;
  frames[2].format.height = 96;  // the same 3072 bytes as 64 x 48
  frames[5].stamp_ns = frames[4].stamp_ns - 2 * kNanosPerSecond;
  ScriptedCamera cam(frames);
  const CaptureCounters c =
      CaptureAll(cam, 8, dir, {64, 48, hal::PixelFormat::kGray8, 30}, Roomy(), {});
  EXPECT_EQ(c.drops(DropReason::kBadFrame), 2u);
  EXPECT_EQ(c.written, 6u);
  ExpectAccounted(c);
  auto reader = dataset::DatasetReader::Open(dir.path());
  ASSERT_TRUE(reader.ok());
  for (std::size_t k = 1; k < (*reader)->frame_count(); ++k)
    EXPECT_GT((*reader)->record(k).capture_time_ns, (*reader)->record(k - 1).capture_time_ns);
}

// A disk slower than the camera (a worn SD card, a USB stick): every write takes 20 ms, every
// data sync 30 ms, about 120 ms a frame.
class SlowDisk final : public dataset::FileLayer {
 public:
  Result<int> Open(const std::filesystem::path& path, int flags, unsigned mode) override {
    return real_.Open(path, flags, mode);
  }
  void Close(int fd) override { real_.Close(fd); }
  Status Pwrite(int fd, const void* data, size_t size, uint64_t offset,
                const std::filesystem::path& path) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return real_.Pwrite(fd, data, size, offset, path);
  }
  Status DataSync(int fd, const std::filesystem::path& path) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    return real_.DataSync(fd, path);
  }
  Status FileSync(int fd, const std::filesystem::path& path) override {
    return real_.FileSync(fd, path);
  }
  Status Truncate(int fd, uint64_t size, const std::filesystem::path& path) override {
    return real_.Truncate(fd, size, path);
  }
  Result<uint64_t> FileSize(int fd, const std::filesystem::path& path) override {
    return real_.FileSize(fd, path);
  }
  Status SyncDirectory(const std::filesystem::path& dir) override {
    return real_.SyncDirectory(dir);
  }
  Status Rename(const std::filesystem::path& from, const std::filesystem::path& to) override {
    return real_.Rename(from, to);
  }
  Status Remove(const std::filesystem::path& path) override { return real_.Remove(path); }

 private:
  dataset::FileLayer& real_ = dataset::PosixFileLayer();
};

// The writer falls behind a 30 fps camera: frames are dropped where the queues fill, counted by
// reason, the camera gets every buffer back (it is never refused one), and what was written is
// committed and reads back clean.
TEST(CapturePipeline, ASlowDiskDropsBehindTheWriterAndNeverHoldsTheCamera) {
  TempDir dir;
  constexpr int kFrames = 45;
  ScriptedCamera cam(FlatFrames(kFrames, hal::PixelFormat::kGray8));
  const auto t0 = std::chrono::steady_clock::now();
  cam.set_gate([t0](std::size_t k) {
    return std::chrono::steady_clock::now() >= t0 + k * std::chrono::milliseconds(33);
  });
  SlowDisk disk;
  PipelineDeps deps;
  deps.files = &disk;
  CaptureOptions o;
  o.queue_capacity = 4;
  o.disk_reserve_bytes = 0;
  const CaptureCounters c =
      CaptureAll(cam, kFrames, dir, {64, 48, hal::PixelFormat::kGray8, 30}, o, deps);
  EXPECT_EQ(c.captured, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(cam.refused_all_lent(), 0u);
  std::printf(
      "slow disk: %llu of %d frames written, %llu dropped (no free buffer %llu, encoder "
      "behind %llu)\n",
      static_cast<unsigned long long>(c.written), kFrames,
      static_cast<unsigned long long>(c.dropped_total()),
      static_cast<unsigned long long>(c.drops(DropReason::kNoFreeBuffer)),
      static_cast<unsigned long long>(c.drops(DropReason::kEncoderBehind)));
  EXPECT_GT(c.dropped_total(), 0u) << "120 ms of disk a frame cannot keep up with 33 ms frames";
  EXPECT_GT(c.written, 0u);
  ExpectAccounted(c);
  auto reader = dataset::DatasetReader::Open(dir.path());
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_EQ((*reader)->frame_count(), c.written);
  auto check = dataset::CheckDataset(dir.path());
  ASSERT_TRUE(check.ok());
  EXPECT_EQ(check->frames_ok, c.written);
}

// An analyzer that does not return until released: a stuck tracker.
class StuckAnalyzer : public FrameAnalyzer {
 public:
  Status Analyze(const FrameView&, FrameAnnotations*) override {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return released_; });
    return Status::Ok();
  }
  void Release() {
    {
      std::lock_guard lock(mu_);
      released_ = true;
    }
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool released_ = false;
};

TEST(CapturePipeline, AStuckStageDropsAndCountsButNeverBlocksTheCamera) {
  TempDir dir;
  ScriptedCamera cam(FlatFrames(200, hal::PixelFormat::kGray8));
  ASSERT_TRUE(cam.Configure().ok());
  ASSERT_TRUE(cam.Activate().ok());
  StuckAnalyzer analyzer;
  PipelineDeps deps;
  deps.camera = &cam;
  deps.analyzer = &analyzer;
  CaptureOptions opt = Roomy();
  opt.queue_capacity = 4;
  auto p =
      CapturePipeline::Start(dir.path(), {}, {64, 48, hal::PixelFormat::kGray8, 30}, opt, deps);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  // Every frame is taken from the camera while the analyzer is stuck on the first one.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (cam.dequeued() < 200 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(cam.dequeued(), 200u);
  CaptureCounters mid = (*p)->counters();
  EXPECT_EQ(mid.captured, 200u);
  EXPECT_EQ(mid.written, 0u);
  // Usually the stuck analyzer's queue fills first; on a loaded machine the encoders may not
  // have run yet either, and their queue fills first. Either way the drops are counted.
  EXPECT_GT(mid.drops(DropReason::kAnalyzerBehind) + mid.drops(DropReason::kNoFreeBuffer) +
                mid.drops(DropReason::kEncoderBehind),
            0u);
  EXPECT_LE(mid.analyze_queue_depth, 4u);
  analyzer.Release();
  ASSERT_TRUE((*p)->Stop().ok());
  const CaptureCounters c = (*p)->counters();
  ExpectAccounted(c);
  // The queue's worth that got in before it filled was written.
  EXPECT_GE(c.written, 4u);
  EXPECT_EQ(c.written, dataset::DatasetReader::Open(dir.path()).value()->frame_count());
}

TEST(CapturePipeline, ACameraFasterThanTheEncodersDropsAndCounts) {
  TempDir dir;
  // Large RGB frames of noise (slow to encode: flat ones encode almost as fast as they are
  // copied) handed out as fast as the capture thread can copy them: the single encoder cannot
  // keep up with a queue of 2.
  std::vector<ScriptedFrame> frames = FlatFrames(300, hal::PixelFormat::kRgb24, 640, 480);
  std::uint32_t lcg = 12345;
  for (ScriptedFrame& f : frames) {
    for (std::uint8_t& b : f.bytes) {
      lcg = lcg * 1664525u + 1013904223u;
      b = static_cast<std::uint8_t>(lcg >> 24);
    }
  }
  ScriptedCamera cam(std::move(frames));
  CaptureOptions opt = Roomy();
  opt.queue_capacity = 2;
  opt.encoder_threads = 1;
  const CaptureCounters c =
      CaptureAll(cam, 300, dir, {640, 480, hal::PixelFormat::kRgb24, 30}, opt, {});
  EXPECT_EQ(c.captured, 300u);
  // Usually the encoder falls behind and the drops are counted; when the scheduler lets it keep
  // up, every frame must have been written. Either way no frame vanishes (ExpectAccounted).
  // (On a loaded machine the analyzer thread, idle here, may be descheduled long enough for its
  // queue of 2 to fill first: those drops count too.)
  const std::uint64_t behind = c.drops(DropReason::kEncoderBehind) +
                               c.drops(DropReason::kNoFreeBuffer) +
                               c.drops(DropReason::kAnalyzerBehind);
  EXPECT_TRUE(behind > 0 || c.written == c.captured)
      << "no drops counted, but " << c.captured - c.written << " frames not written";
  ExpectAccounted(c);
  auto reader = dataset::DatasetReader::Open(dir.path());
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->frame_count(), c.written);
  // Written frames keep capture order; those after a drop say so.
  for (std::size_t k = 1; k < (*reader)->frame_count(); ++k) {
    const auto& prev = (*reader)->record(k - 1);
    const auto& r = (*reader)->record(k);
    ASSERT_GT(r.frame_number, prev.frame_number);
    EXPECT_EQ((r.flags & dataset::kFlagDroppedPredecessor) != 0,
              r.frame_number != prev.frame_number + 1);
  }
}

TEST(CapturePipeline, DiskReserveStopsTheRunCleanlyAndReportsWhy) {
  TempDir dir;
  ScriptedCamera cam(FlatFrames(400, hal::PixelFormat::kGray8));
  std::atomic<int> checks{0};
  std::mutex mu;
  std::vector<StopInfo> stops;
  PipelineDeps deps;
  // 30 checks above the reserve, then below it.
  deps.free_space = [&](const std::filesystem::path&) -> Result<std::uint64_t> {
    return checks.fetch_add(1) < 30 ? std::uint64_t{200} << 20 : std::uint64_t{50} << 20;
  };
  deps.on_stop = [&](const StopInfo& s) {
    std::lock_guard lock(mu);
    stops.push_back(s);
  };
  CaptureOptions opt = Roomy();
  opt.queue_capacity = 8;
  opt.disk_reserve_bytes = std::uint64_t{100} << 20;
  opt.disk_check_frames = 1;
  // One frame at a time (frame k only once frame k - 1 reached the writer, which asks the pose
  // provider), and no more than 40, so the reserve, not the camera running out, ends the run.
  struct Seen : PoseProvider {
    bool At(std::int64_t, PoseSample*) override {
      n.fetch_add(1);
      return false;
    }
    std::atomic<std::size_t> n{0};
  } seen;
  deps.poses = &seen;
  cam.set_gate([&](std::size_t k) { return k < 40 && k <= seen.n.load(); });
  Status st;
  StopInfo info;
  const CaptureCounters c =
      CaptureAll(cam, 400, dir, {64, 48, hal::PixelFormat::kGray8, 30}, opt, deps, &st, &info);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(info.reason, StopReason::kDiskReserve)
      << "written " << c.written << " checks " << checks.load() << " captured " << c.captured;
  EXPECT_NE(info.message.find(dir.path().string()), std::string::npos) << info.message;
  EXPECT_NE(info.message.find("below the reserve of 100 MiB"), std::string::npos) << info.message;
  {
    std::lock_guard lock(mu);
    ASSERT_EQ(stops.size(), 1u);  // reported once
    EXPECT_EQ(stops[0].reason, StopReason::kDiskReserve);
  }
  ExpectAccounted(c);
  EXPECT_EQ(c.committed, c.written);
  // Check 0 was at Start; checks 1..29 passed after frames 0..28, check 30 after frame 29 failed.
  EXPECT_GE(c.written, 30u);
  EXPECT_LE(c.written, 31u);
  EXPECT_EQ(c.dropped_total(), 0u);
  auto check = dataset::CheckDataset(dir.path());
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->issues.empty());
  EXPECT_EQ(check->frames_ok, c.written);
}

TEST(CapturePipeline, StartIsRefusedBelowTheReserve) {
  TempDir dir;
  ScriptedCamera cam(FlatFrames(1, hal::PixelFormat::kGray8));
  ASSERT_TRUE(cam.Configure().ok());
  PipelineDeps deps;
  deps.camera = &cam;
  deps.free_space = [](const std::filesystem::path&) -> Result<std::uint64_t> {
    return std::uint64_t{10} << 20;
  };
  CaptureOptions opt;
  opt.disk_reserve_bytes = std::uint64_t{100} << 20;
  auto p =
      CapturePipeline::Start(dir.path(), {}, {64, 48, hal::PixelFormat::kGray8, 30}, opt, deps);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), StatusCode::kOutOfSpace);
  EXPECT_NE(p.status().message().find("10 MiB free"), std::string::npos);
  deps.camera = nullptr;
  EXPECT_EQ(CapturePipeline::Start(dir.path(), {}, {}, CaptureOptions{}, deps).status().code(),
            StatusCode::kInvalidArgument);
}

// A real write failure from the kernel: RLIMIT_FSIZE makes write() fail with EFBIG (what the
// dataset writer reports as out of space, like ENOSPC) once a segment would pass the limit. A
// small tmpfs or loop filesystem for a real ENOSPC needs privileges this test cannot assume.
TEST(CapturePipeline, AWriteFailureFromTheKernelStopsWithoutLosingCommittedFrames) {
  TempDir dir;
  ScriptedCamera cam(FlatFrames(400, hal::PixelFormat::kRgb24, 128, 128));
  StopInfo info;
  Status st;
  CaptureCounters c;
  {
    struct rlimit old {};
    ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
    void (*old_handler)(int) = signal(SIGXFSZ, SIG_IGN);
    struct rlimit lim = old;
    lim.rlim_cur = rlim_t{100} * 1024;  // bytes per file
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &lim), 0);
    CaptureOptions opt = Roomy();
    c = CaptureAll(cam, 400, dir, {128, 128, hal::PixelFormat::kRgb24, 30}, opt, {}, &st, &info);
    setrlimit(RLIMIT_FSIZE, &old);
    static_cast<void>(signal(SIGXFSZ, old_handler));
  }
  EXPECT_EQ(st.code(), StatusCode::kOutOfSpace) << st.ToString();
  EXPECT_EQ(info.reason, StopReason::kDiskFull) << info.message;
  EXPECT_NE(info.message.find("frames committed"), std::string::npos) << info.message;
  EXPECT_EQ(c.drops(DropReason::kWriteFailed), 1u);
  EXPECT_GT(c.written, 0u);
  EXPECT_LT(c.written, 400u);
  ExpectAccounted(c);
  // Everything written before the failure is committed and reads back intact.
  auto check = dataset::CheckDataset(dir.path());
  ASSERT_TRUE(check.ok()) << check.status().ToString();
  EXPECT_FALSE(check->has_corruption());
  EXPECT_FALSE(check->has_torn_tail());
  EXPECT_EQ(check->frames_ok, c.written);
}

TEST(CapturePipeline, StopIsIdempotentAndCountersAreReadableWhileRunning) {
  TempDir dir;
  ScriptedCamera cam(FlatFrames(30, hal::PixelFormat::kGray8));
  ASSERT_TRUE(cam.Configure().ok());
  ASSERT_TRUE(cam.Activate().ok());
  PipelineDeps deps;
  deps.camera = &cam;
  auto p =
      CapturePipeline::Start(dir.path(), {}, {64, 48, hal::PixelFormat::kGray8, 30}, Roomy(), deps);
  ASSERT_TRUE(p.ok());
  EXPECT_TRUE((*p)->running());
  while (cam.dequeued() < 30) {
    const CaptureCounters c = (*p)->counters();
    EXPECT_LE(c.written, c.captured);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE((*p)->Stop().ok());
  EXPECT_TRUE((*p)->Stop().ok());
  EXPECT_FALSE((*p)->running());
  EXPECT_EQ((*p)->stop_info().reason, StopReason::kRequested);
  const CaptureCounters c = (*p)->counters();
  EXPECT_EQ(c.written, 30u);
  EXPECT_GT(c.cpu.capture_ns, 0);
  EXPECT_GT(c.cpu.encode_ns, 0);
  EXPECT_GT(c.encode_ms_p50, 0.0);
  EXPECT_GE(c.encode_ms_p99, c.encode_ms_p50);
}

TEST(CaptureOptionsTest, ParseReadsEveryFieldAndNamesBadOnes) {
  auto doc = config::Document::LoadString(
      "jpeg_quality: 75\nencoder_threads: 3\nqueue_capacity: 16\ndisk_reserve_mb: 64\n"
      "disk_check_frames: 10\ndisk_check_interval_s: 0.5\nsegment_max_mb: 8\n"
      "durability: {every_frames: 30, every_ms: 200}\n",
      "capture.yaml");
  ASSERT_TRUE(doc.ok());
  const CaptureOptions o = CaptureOptions::Parse(doc->root());
  ASSERT_TRUE(doc->status().ok()) << doc->status().ToString();
  EXPECT_EQ(o.jpeg_quality, 75);
  EXPECT_EQ(o.encoder_threads, 3);
  EXPECT_EQ(o.queue_capacity, 16);
  EXPECT_EQ(o.disk_reserve_bytes, std::uint64_t{64} << 20);
  EXPECT_EQ(o.disk_check_frames, 10);
  EXPECT_EQ(o.disk_check_interval_ns, 500'000'000);
  EXPECT_EQ(o.segment_max_bytes, std::uint64_t{8} << 20);
  EXPECT_EQ(o.durability.every_frames, 30u);
  EXPECT_EQ(o.durability.every_interval, std::chrono::milliseconds(200));
  EXPECT_TRUE(o.Validate().ok());

  auto bad = config::Document::LoadString("jpeg_quality: 101\nqueue_capcity: 4\n", "capture.yaml");
  ASSERT_TRUE(bad.ok());
  (void)CaptureOptions::Parse(bad->root());
  const std::string msg = bad->status().message();
  EXPECT_NE(msg.find("capture.yaml:1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("jpeg_quality"), std::string::npos) << msg;
  EXPECT_NE(msg.find("queue_capacity"), std::string::npos) << msg;  // did-you-mean

  // Defaults when the section is absent; 90 is the default quality.
  EXPECT_EQ(CaptureOptions::Parse(config::Node()).jpeg_quality, 90);
  CaptureOptions v;
  v.encoder_threads = 0;
  EXPECT_NE(v.Validate().message().find("encoder_threads"), std::string::npos);
}

}  // namespace
}  // namespace soi::cart::capture
