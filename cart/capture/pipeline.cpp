#include "soi/cart/capture/pipeline.hpp"

#include <sys/statvfs.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "soi/common/core/log.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/dataset/writer.hpp"
#include "soi/common/image/jpeg.hpp"

namespace soi::cart::capture {

std::string_view DropReasonName(DropReason r) {
  switch (r) {
    case DropReason::kNoFreeBuffer: return "no_free_buffer";
    case DropReason::kAnalyzerBehind: return "analyzer_behind";
    case DropReason::kEncoderBehind: return "encoder_behind";
    case DropReason::kCameraGap: return "camera_gap";
    case DropReason::kBadFrame: return "bad_frame";
    case DropReason::kEncodeFailed: return "encode_failed";
    case DropReason::kWriteFailed: return "write_failed";
    case DropReason::kStopping: return "stopping";
  }
  return "unknown";
}

std::string_view StopReasonName(StopReason r) {
  switch (r) {
    case StopReason::kNone: return "none";
    case StopReason::kRequested: return "requested";
    case StopReason::kDiskReserve: return "disk_reserve";
    case StopReason::kDiskFull: return "disk_full";
    case StopReason::kWriteError: return "write_error";
    case StopReason::kCameraError: return "camera_error";
  }
  return "unknown";
}

std::uint64_t CaptureCounters::dropped_total() const {
  std::uint64_t n = 0;
  for (int i = 0; i < kDropReasonCount; ++i)
    if (i != static_cast<int>(DropReason::kCameraGap)) n += dropped[i];
  return n;
}

Result<std::uint64_t> StatvfsFreeSpace(const std::filesystem::path& dir) {
  struct statvfs s {};
  if (statvfs(dir.c_str(), &s) != 0) return ErrnoStatus("statvfs " + dir.string(), errno);
  return static_cast<std::uint64_t>(s.f_bavail) * static_cast<std::uint64_t>(s.f_frsize);
}

namespace {

std::int64_t ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

// A bounded FIFO of slot indices. Written by hand because the standard library has none; a
// mutex and condition variable are plenty at camera rates (tens of operations per frame).
class IndexQueue {
 public:
  explicit IndexQueue(std::size_t capacity) : capacity_(capacity) {}
  // Never blocks: false when full or closed.
  bool TryPush(int v) {
    {
      std::lock_guard lock(mu_);
      if (closed_ || q_.size() >= capacity_) return false;
      q_.push_back(v);
    }
    cv_.notify_one();
    return true;
  }
  bool TryPop(int* out) {
    std::lock_guard lock(mu_);
    if (q_.empty()) return false;
    *out = q_.front();
    q_.pop_front();
    return true;
  }
  // Blocks until an item comes; false once closed and empty.
  bool Pop(int* out) {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return closed_ || !q_.empty(); });
    if (q_.empty()) return false;
    *out = q_.front();
    q_.pop_front();
    return true;
  }
  void Close() {
    {
      std::lock_guard lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  std::size_t size() const {
    std::lock_guard lock(mu_);
    return q_.size();
  }

 private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<int> q_;  // never exceeds capacity_, so its blocks are reused
  std::size_t capacity_;
  bool closed_ = false;
};

// Encode times in 0.1 ms buckets up to 1 s (the last bucket takes the rest).
class Histogram {
 public:
  void Add(std::int64_t ns) {
    const std::int64_t b = std::clamp<std::int64_t>(ns / (100 * kNanosPerMicro), 0, kBuckets - 1);
    buckets_[static_cast<std::size_t>(b)].fetch_add(1, std::memory_order_relaxed);
  }
  double QuantileMs(double q) const {
    std::uint64_t total = 0;
    for (const auto& b : buckets_) total += b.load(std::memory_order_relaxed);
    if (total == 0) return 0;
    const auto want = static_cast<std::uint64_t>(q * static_cast<double>(total - 1)) + 1;
    std::uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += buckets_[static_cast<std::size_t>(i)].load(std::memory_order_relaxed);
      if (seen >= want) return (i + 0.5) * 0.1;
    }
    return kBuckets * 0.1;
  }

 private:
  static constexpr int kBuckets = 10000;
  std::array<std::atomic<std::uint64_t>, kBuckets> buckets_{};
};

std::size_t ExpectedBytes(const hal::FrameFormat& f) {
  const auto px = static_cast<std::size_t>(f.width) * static_cast<std::size_t>(f.height);
  switch (f.pixel_format) {
    case hal::PixelFormat::kGray8: return px;
    case hal::PixelFormat::kRgb24: return px * 3;
    case hal::PixelFormat::kYuyv: return px * 2;
    case hal::PixelFormat::kMjpeg: return 0;  // variable
  }
  return 0;
}

struct Slot {
  std::vector<std::uint8_t> raw;  // the camera's bytes
  std::size_t raw_size = 0;
  hal::CameraFrame meta;  // data is left empty: the camera buffer was given back
  std::uint64_t index = 0;
  FrameAnnotations annotations;
  bool bad_frame = false;
  std::vector<std::uint8_t> jpeg;
  bool encode_failed = false;
  std::string error;  // why bad_frame / encode_failed
  std::atomic<int> pending{0};
};

// What both kinds of start refuse: bad options, no camera, a frame without pixels.
Status CheckStart(const hal::FrameFormat& format, const CaptureOptions& options,
                  const PipelineDeps& deps) {
  SOI_RETURN_IF_ERROR(options.Validate().WithContext("capture options"));
  if (deps.camera == nullptr) return InvalidArgument("capture: no camera given");
  if (format.width <= 0 || format.height <= 0) {
    return InvalidArgument("capture: frame format " + std::to_string(format.width) + "x" +
                           std::to_string(format.height) + ": expected a positive size");
  }
  return Status::Ok();
}

}  // namespace

struct CapturePipeline::Impl {
  std::filesystem::path dir;
  CaptureOptions options;
  PipelineDeps deps;
  const Clock* clock = nullptr;
  std::unique_ptr<dataset::DatasetWriter> writer;
  std::vector<image::JpegEncoder> encoders;
  std::optional<image::JpegDecoder> decoder;  // the analyzer thread's
  dataset::FrameRecord record_;               // the writer thread's, reused

  std::vector<Slot> slots;
  IndexQueue free_q, analyze_q, encode_q, done_q;
  std::vector<int> reorder;  // by index % size, -1 when empty

  std::thread capture_thread, analyze_thread, writer_thread;
  std::vector<std::thread> encode_threads;

  std::atomic<bool> accepting{true};
  std::atomic<bool> running{true};
  std::mutex stop_mu;
  StopInfo stop;
  bool stopped = false;
  Status close_status;
  Status first_error;  // the writer thread's first failed append (read after it is joined)

  // Counters.
  std::atomic<std::uint64_t> captured{0}, analyzed{0}, analyze_errors{0}, encoded{0},
      passed_through{0}, written{0}, committed{0}, not_recorded{0}, camera_timeouts{0},
      camera_errors{0}, buffer_growths{0}, bytes_written{0}, disk_checks{0}, last_free{0};
  std::array<std::atomic<std::uint64_t>, kDropReasonCount> dropped{};
  std::atomic<std::size_t> reorder_depth{0};
  std::atomic<std::uint64_t> taken_end{0};  // one past the newest frame placed or dropped
  std::atomic<std::int64_t> cpu_capture{0}, cpu_analyze{0}, cpu_write{0};
  std::unique_ptr<std::atomic<std::int64_t>[]> cpu_encode;
  Histogram encode_hist;

  Impl(std::size_t n_slots, std::size_t cap)
      : free_q(n_slots), analyze_q(cap), encode_q(cap), done_q(n_slots) {}

  void Drop(DropReason r, std::uint64_t n = 1) {
    dropped[static_cast<std::size_t>(r)].fetch_add(n, std::memory_order_relaxed);
  }

  // Records the first stop reason, stops intake and tells the daemon.
  void TriggerStop(StopReason reason, std::string message) {
    bool notify = true;
    {
      std::lock_guard lock(stop_mu);
      // An error while a requested stop drains still replaces it: the daemon must learn that
      // frames were lost. The callback is for stops the daemon did not ask for.
      if (stop.reason == StopReason::kRequested) {
        notify = false;
      } else if (stop.reason != StopReason::kNone) {
        return;
      }
      stop.reason = reason;
      stop.message = std::move(message);
    }
    accepting.store(false);
    GetLogger("cart.capture")
        ->warn("capture stopping ({}): {}", StopReasonName(reason), stop.message);
    if (notify && deps.on_stop) deps.on_stop(stop);
  }

  void Finish(int s) {
    if (slots[static_cast<std::size_t>(s)].pending.fetch_sub(1, std::memory_order_acq_rel) == 1)
      done_q.TryPush(s);  // sized for every slot: never full
  }

  void CaptureLoop();
  void AnalyzeLoop();
  void EncodeLoop(std::size_t k);
  void WriterLoop();
  void WriteOne(Slot& slot, bool& write_stopped, bool& have_last, std::uint64_t& last_seq,
                int& since_check, std::int64_t& last_check_ns);
  bool CheckDisk(std::uint64_t after_frame);

  // False in the live mode: no writer, no encoders.
  bool recording = true;
  std::size_t slots_wanted = 0;
  // Appending to an existing dataset (a resumed run): frame numbers continue after its last.
  bool appending = false;
  std::uint64_t frame_base = 0;
  bool have_first_seq = false;
  std::uint64_t first_seq = 0;
  hal::FrameFormat negotiated;  // what the camera agreed to deliver
  std::int64_t last_bad_log_ns = -kNanosPerSecond;

  // A frame the camera garbled, dropped whole; the log says why, at most once a second.
  void BadFrame(const std::string& why) {
    Drop(DropReason::kBadFrame);
    const std::int64_t now = clock->NowNs();
    if (now - last_bad_log_ns < kNanosPerSecond) return;
    last_bad_log_ns = now;
    GetLogger("cart.capture")->warn("camera frame dropped: {}", why);
  }
};

void CapturePipeline::Impl::CaptureLoop() {
  hal::CameraSource& camera = *deps.camera;
  bool have_last = false;
  std::uint64_t last_seq = 0;
  bool have_stamp = false;
  std::int64_t last_stamp = 0;
  std::uint64_t next_index = 0;
  int consecutive_errors = 0;
  while (accepting.load(std::memory_order_relaxed)) {
    hal::CameraFrame f;
    const Status st = camera.Dequeue(options.dequeue_timeout_ns, &f);
    if (!st.ok()) {
      if (st.code() == StatusCode::kTimeout) {
        camera_timeouts.fetch_add(1, std::memory_order_relaxed);
      } else {
        camera_errors.fetch_add(1, std::memory_order_relaxed);
        if (++consecutive_errors >= options.max_camera_errors) {
          TriggerStop(StopReason::kCameraError,
                      camera.name() + ": " + std::to_string(consecutive_errors) +
                          " Dequeue errors in a row, last: " + st.ToString());
        }
      }
      cpu_capture.store(ThreadCpuNs(), std::memory_order_relaxed);
      continue;
    }
    consecutive_errors = 0;
    // Published when this iteration has placed the frame or dropped it (WaitTaken).
    struct Taken {
      std::atomic<std::uint64_t>& end;
      std::uint64_t sequence;
      ~Taken() { end.store(sequence + 1, std::memory_order_release); }
    } taken{taken_end, f.sequence};
    captured.fetch_add(1, std::memory_order_relaxed);
    if (have_last && f.sequence > last_seq + 1)
      Drop(DropReason::kCameraGap, f.sequence - last_seq - 1);
    have_last = true;
    last_seq = f.sequence;

    auto requeue = [&] {
      if (!camera.Requeue(f.buffer_id).ok()) camera_errors.fetch_add(1, std::memory_order_relaxed);
    };
    const std::size_t expected = ExpectedBytes(f.format);
    if ((expected != 0 && f.data.size() != expected) || f.data.empty()) {
      requeue();
      BadFrame("frame " + std::to_string(f.sequence) + " has " + std::to_string(f.data.size()) +
               " bytes, expected " + std::to_string(expected));
      continue;
    }
    // Another size than negotiated, or a stamp before its predecessor's (a sensor clock glitch:
    // the pose would be looked up at the wrong time and the dataset's order broken).
    if (f.format.width != negotiated.width || f.format.height != negotiated.height) {
      requeue();
      BadFrame("frame " + std::to_string(f.sequence) + " is " + std::to_string(f.format.width) +
               "x" + std::to_string(f.format.height) + ", negotiated " +
               std::to_string(negotiated.width) + "x" + std::to_string(negotiated.height));
      continue;
    }
    if (have_stamp && f.stamp_ns < last_stamp) {
      requeue();
      BadFrame("frame " + std::to_string(f.sequence) + " is stamped " +
               std::to_string((last_stamp - f.stamp_ns) / kNanosPerMilli) +
               " ms before its predecessor");
      continue;
    }
    have_stamp = true;
    last_stamp = f.stamp_ns;
    int s = -1;
    if (!free_q.TryPop(&s)) {
      requeue();
      Drop(DropReason::kNoFreeBuffer);
      continue;
    }
    // Only this thread pushes to these queues, so a size below capacity stays below it.
    if (analyze_q.size() >= static_cast<std::size_t>(options.queue_capacity)) {
      requeue();
      free_q.TryPush(s);
      Drop(DropReason::kAnalyzerBehind);
      continue;
    }
    if (recording && encode_q.size() >= static_cast<std::size_t>(options.queue_capacity)) {
      requeue();
      free_q.TryPush(s);
      Drop(DropReason::kEncoderBehind);
      continue;
    }
    Slot& slot = slots[static_cast<std::size_t>(s)];
    if (f.data.size() > slot.raw.capacity()) buffer_growths.fetch_add(1, std::memory_order_relaxed);
    slot.raw.resize(std::max(slot.raw.size(), f.data.size()));
    std::memcpy(slot.raw.data(), f.data.data(), f.data.size());
    slot.raw_size = f.data.size();
    slot.meta = f;
    slot.meta.data = {};
    requeue();  // the camera gets its buffer back before any processing
    slot.index = next_index++;
    slot.bad_frame = false;
    slot.encode_failed = false;
    slot.error.clear();
    slot.annotations.Clear();
    slot.pending.store(recording ? 2 : 1, std::memory_order_relaxed);
    analyze_q.TryPush(s);
    if (recording) encode_q.TryPush(s);
    cpu_capture.store(ThreadCpuNs(), std::memory_order_relaxed);
  }
  cpu_capture.store(ThreadCpuNs(), std::memory_order_relaxed);
}

void CapturePipeline::Impl::AnalyzeLoop() {
  image::Image gray;
  int s = -1;
  while (analyze_q.Pop(&s)) {
    Slot& slot = slots[static_cast<std::size_t>(s)];
    const hal::FrameFormat& fmt = slot.meta.format;
    image::ConstImageView view;
    bool have_view = true;
    const int w = fmt.width, h = fmt.height;
    switch (fmt.pixel_format) {
      case hal::PixelFormat::kGray8:
        view = {slot.raw.data(), w, h, static_cast<std::size_t>(w), image::PixelFormat::kGray8};
        break;
      case hal::PixelFormat::kRgb24:
      case hal::PixelFormat::kYuyv: {
        if (deps.analyzer == nullptr && deps.preview == nullptr) break;
        const bool rgb = fmt.pixel_format == hal::PixelFormat::kRgb24;
        const cv::Mat src(h, w, rgb ? CV_8UC3 : CV_8UC2, slot.raw.data());
        if (!gray.Reset(w, h, image::PixelFormat::kGray8).ok()) {
          have_view = false;
          break;
        }
        cv::Mat dst = gray.AsMat();
        cv::cvtColor(src, dst, rgb ? cv::COLOR_RGB2GRAY : cv::COLOR_YUV2GRAY_YUYV);
        view = gray.view();
        break;
      }
      case hal::PixelFormat::kMjpeg: {
        // Decoded once, here, even without an analyzer: a frame that does not decode is not
        // stored, so the dataset never holds an unreadable frame.
        image::JpegDecodeOptions dopt;
        dopt.output = image::JpegDecodeOptions::Output::kGray8;
        const Status st = decoder->Decode({slot.raw.data(), slot.raw_size}, &gray, dopt);
        if (!st.ok()) {
          slot.bad_frame = true;
          slot.error = "MJPEG frame " + std::to_string(slot.meta.sequence) + ": " + st.ToString();
          have_view = false;
        } else {
          view = gray.view();
        }
        break;
      }
    }
    if (deps.analyzer != nullptr && have_view && !slot.bad_frame) {
      FrameView fv{view, slot.meta.sequence, slot.meta.stamp_ns, slot.meta.exposure};
      if (!deps.analyzer->Analyze(fv, &slot.annotations).ok()) {
        analyze_errors.fetch_add(1, std::memory_order_relaxed);
        slot.annotations.Clear();
      }
    }
    if (deps.preview != nullptr && have_view && !slot.bad_frame && !view.empty())
      (void)deps.preview->Offer(view, slot.meta.stamp_ns);
    analyzed.fetch_add(1, std::memory_order_relaxed);
    cpu_analyze.store(ThreadCpuNs(), std::memory_order_relaxed);
    Finish(s);
  }
}

void CapturePipeline::Impl::EncodeLoop(std::size_t k) {
  image::JpegEncoder& enc = encoders[k];
  image::Image rgb;
  image::JpegEncodeOptions jopt;
  jopt.quality = options.jpeg_quality;
  int s = -1;
  while (encode_q.Pop(&s)) {
    Slot& slot = slots[static_cast<std::size_t>(s)];
    const hal::FrameFormat& fmt = slot.meta.format;
    const int w = fmt.width, h = fmt.height;
    const auto t0 = std::chrono::steady_clock::now();
    Status st;
    switch (fmt.pixel_format) {
      case hal::PixelFormat::kMjpeg: passed_through.fetch_add(1, std::memory_order_relaxed); break;
      case hal::PixelFormat::kGray8:
        st = enc.EncodeTo(
            {slot.raw.data(), w, h, static_cast<std::size_t>(w), image::PixelFormat::kGray8}, jopt,
            &slot.jpeg);
        break;
      case hal::PixelFormat::kRgb24:
        st = enc.EncodeTo(
            {slot.raw.data(), w, h, static_cast<std::size_t>(w) * 3, image::PixelFormat::kRgb8},
            jopt, &slot.jpeg);
        break;
      case hal::PixelFormat::kYuyv: {
        st = rgb.Reset(w, h, image::PixelFormat::kRgb8);
        if (st.ok()) {
          cv::Mat dst = rgb.AsMat();
          cv::cvtColor(cv::Mat(h, w, CV_8UC2, slot.raw.data()), dst, cv::COLOR_YUV2RGB_YUYV);
          st = enc.EncodeTo(rgb.view(), jopt, &slot.jpeg);
        }
        break;
      }
    }
    if (!st.ok()) {
      slot.encode_failed = true;
      slot.error = "frame " + std::to_string(slot.meta.sequence) + ": " + st.ToString();
    }
    encode_hist.Add(
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0)
            .count());
    encoded.fetch_add(1, std::memory_order_relaxed);
    cpu_encode[k].store(ThreadCpuNs(), std::memory_order_relaxed);
    Finish(s);
  }
}

bool CapturePipeline::Impl::CheckDisk(std::uint64_t after_frame) {
  disk_checks.fetch_add(1, std::memory_order_relaxed);
  Result<std::uint64_t> free = deps.free_space(dir);
  if (!free.ok()) {
    GetLogger("cart.capture")
        ->warn("free-space check of {} failed: {}", dir.string(), free.status().ToString());
    return true;
  }
  last_free.store(*free, std::memory_order_relaxed);
  if (*free >= options.disk_reserve_bytes) return true;
  // Commit now so the frames written so far are durable even if the daemon is slow to stop us.
  const Status st = writer->Commit();
  committed.store(writer->committed_frames(), std::memory_order_relaxed);
  TriggerStop(StopReason::kDiskReserve, "dataset " + dir.string() + ": free space " +
                                            std::to_string(*free >> 20) +
                                            " MiB is below the reserve of " +
                                            std::to_string(options.disk_reserve_bytes >> 20) +
                                            " MiB after frame " + std::to_string(after_frame) +
                                            (st.ok() ? "" : "; commit failed: " + st.ToString()));
  return false;
}

void CapturePipeline::Impl::WriteOne(Slot& slot, bool& write_stopped, bool& have_last,
                                     std::uint64_t& last_seq, int& since_check,
                                     std::int64_t& last_check_ns) {
  if (slot.bad_frame) {
    Drop(DropReason::kBadFrame);
    GetLogger("cart.capture")->warn("frame dropped: {}", slot.error);
    return;
  }
  if (slot.encode_failed) {
    Drop(DropReason::kEncodeFailed);
    GetLogger("cart.capture")->warn("frame dropped: {}", slot.error);
    return;
  }
  if (!recording) {
    not_recorded.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (write_stopped) {
    Drop(DropReason::kStopping);
    return;
  }
  dataset::FrameRecord& r = record_;
  if (appending) {
    if (!have_first_seq) {
      first_seq = slot.meta.sequence;
      have_first_seq = true;
    }
    r.frame_number = frame_base + (slot.meta.sequence - first_seq);
  } else {
    r.frame_number = slot.meta.sequence;
  }
  r.capture_time_ns = slot.meta.stamp_ns;
  r.exposure_us = static_cast<std::uint32_t>(std::clamp(slot.meta.exposure.exposure_us, 0.0, 4e9));
  r.gain = static_cast<float>(slot.meta.exposure.gain);
  const FrameAnnotations& a = slot.annotations;
  r.flags = a.flags;
  PoseSample ps;
  const bool have_pose = deps.poses != nullptr && deps.poses->At(slot.meta.stamp_ns, &ps);
  r.encoder_left = have_pose ? ps.encoder_left : 0;
  r.encoder_right = have_pose ? ps.encoder_right : 0;
  r.odom_x = have_pose ? ps.odom_x : 0;
  r.odom_y = have_pose ? ps.odom_y : 0;
  r.odom_theta = have_pose ? ps.odom_theta : 0;
  if (a.has_pose) {
    r.position = a.position;
    r.orientation = a.orientation;
    r.covariance = a.covariance;
  } else if (have_pose && ps.has_live_pose) {
    r.position = ps.position;
    r.orientation = ps.orientation;
    r.covariance = ps.covariance;
  } else {
    r.position = {};
    r.orientation = {1.0, 0.0, 0.0, 0.0};
    r.covariance = {};
    r.flags |= dataset::kFlagPoseInvalid;
  }
  if (have_last && slot.meta.sequence != last_seq + 1) r.flags |= dataset::kFlagDroppedPredecessor;
  r.detections.assign(a.detections.begin(), a.detections.end());  // reuses capacity
  const bool mjpeg = slot.meta.format.pixel_format == hal::PixelFormat::kMjpeg;
  const std::span<const std::uint8_t> bytes =
      mjpeg ? std::span<const std::uint8_t>(slot.raw.data(), slot.raw_size)
            : std::span<const std::uint8_t>(slot.jpeg);
  const Status st = writer->Append(r, bytes);
  if (!st.ok()) {
    Drop(DropReason::kWriteFailed);
    write_stopped = true;
    first_error = st;
    committed.store(writer->committed_frames(), std::memory_order_relaxed);
    TriggerStop(
        st.code() == StatusCode::kOutOfSpace ? StopReason::kDiskFull : StopReason::kWriteError,
        "dataset " + dir.string() + ": " + st.ToString() + " (" +
            std::to_string(writer->committed_frames()) + " frames committed)");
    return;
  }
  have_last = true;
  last_seq = slot.meta.sequence;
  written.fetch_add(1, std::memory_order_relaxed);
  bytes_written.fetch_add(bytes.size(), std::memory_order_relaxed);
  committed.store(writer->committed_frames(), std::memory_order_relaxed);
  const std::int64_t now = clock->NowNs();
  if (++since_check >= options.disk_check_frames ||
      now - last_check_ns >= options.disk_check_interval_ns) {
    since_check = 0;
    last_check_ns = now;
    if (accepting.load()) CheckDisk(slot.meta.sequence);
  }
}

void CapturePipeline::Impl::WriterLoop() {
  std::uint64_t next = 0;
  bool write_stopped = false, have_last = false;
  std::uint64_t last_seq = 0;
  int since_check = 0;
  std::int64_t last_check_ns = clock->NowNs();
  const std::size_t n = reorder.size();
  int s = -1;
  while (done_q.Pop(&s)) {
    reorder[slots[static_cast<std::size_t>(s)].index % n] = s;
    reorder_depth.fetch_add(1, std::memory_order_relaxed);
    while (reorder[next % n] >= 0) {
      const int ready = reorder[next % n];
      reorder[next % n] = -1;
      reorder_depth.fetch_sub(1, std::memory_order_relaxed);
      WriteOne(slots[static_cast<std::size_t>(ready)], write_stopped, have_last, last_seq,
               since_check, last_check_ns);
      ++next;
      free_q.TryPush(ready);
      cpu_write.store(ThreadCpuNs(), std::memory_order_relaxed);
    }
  }
  cpu_write.store(ThreadCpuNs(), std::memory_order_relaxed);
}

Result<std::unique_ptr<CapturePipeline>> CapturePipeline::Start(const std::filesystem::path& dir,
                                                                const dataset::Metadata& metadata,
                                                                const hal::FrameFormat& format,
                                                                const CaptureOptions& options,
                                                                PipelineDeps deps) {
  SOI_RETURN_IF_ERROR(CheckStart(format, options, deps));
  if (!deps.free_space) deps.free_space = StatvfsFreeSpace;
  const Clock* clock = deps.clock != nullptr ? deps.clock : &SteadyClock::Instance();

  // Refuse to start a run that would stop at once.
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError("capture: creating " + dir.string() + ": " + ec.message());
  SOI_ASSIGN_OR_RETURN(const std::uint64_t free, deps.free_space(dir));
  if (free < options.disk_reserve_bytes) {
    return OutOfSpace("capture: " + dir.string() + " has " + std::to_string(free >> 20) +
                      " MiB free, below the reserve of " +
                      std::to_string(options.disk_reserve_bytes >> 20) + " MiB");
  }

  const std::size_t cap = static_cast<std::size_t>(options.queue_capacity);
  const std::size_t n_slots = 2 * cap + static_cast<std::size_t>(options.encoder_threads) + 2;
  auto impl = std::make_unique<Impl>(n_slots, cap);
  impl->slots_wanted = n_slots;
  impl->dir = dir;
  impl->options = options;
  impl->deps = std::move(deps);
  impl->clock = clock;
  impl->last_free.store(free);

  dataset::WriterOptions wopt;
  wopt.segment_max_bytes = options.segment_max_bytes;
  wopt.durability = options.durability;
  wopt.files = impl->deps.files;
  if (impl->deps.clock != nullptr) {
    const Clock* c = impl->deps.clock;
    wopt.clock = [c] { return std::chrono::nanoseconds(c->NowNs()); };
  }

  if (options.append && std::filesystem::exists(dir / "metadata.json", ec)) {
    // A killed capture leaves a torn tail; trim it (committed frames are kept) and go on.
    SOI_ASSIGN_OR_RETURN(const dataset::RepairReport repair,
                         impl->deps.files != nullptr
                             ? dataset::RepairDataset(dir, {}, *impl->deps.files)
                             : dataset::RepairDataset(dir));
    if (repair.records_trimmed > 0 || repair.index_bytes_trimmed > 0) {
      GetLogger("cart.capture")
          ->info("{}: trimmed a torn tail of {} index bytes ({} uncommitted records)", dir.string(),
                 repair.index_bytes_trimmed, repair.records_trimmed);
    }
    {
      SOI_ASSIGN_OR_RETURN(auto reader, dataset::DatasetReader::Open(dir));
      if (reader->frame_count() > 0)
        impl->frame_base = reader->record(reader->frame_count() - 1).frame_number + 1;
    }
    impl->appending = true;
    SOI_ASSIGN_OR_RETURN(impl->writer, dataset::DatasetWriter::OpenForAppend(dir, wopt));
  } else {
    SOI_ASSIGN_OR_RETURN(impl->writer, dataset::DatasetWriter::Create(dir, metadata, wopt));
  }

  return Launch(std::move(impl), format);
}

Result<std::unique_ptr<CapturePipeline>> CapturePipeline::Launch(std::unique_ptr<Impl> impl,
                                                                 const hal::FrameFormat& format) {
  const CaptureOptions& options = impl->options;
  const std::size_t n_slots = impl->slots_wanted;
  impl->negotiated = format;
  SOI_ASSIGN_OR_RETURN(image::JpegDecoder dec, image::JpegDecoder::Create());
  impl->decoder.emplace(std::move(dec));
  const int n_encoders = impl->recording ? options.encoder_threads : 0;
  for (int i = 0; i < n_encoders; ++i) {
    SOI_ASSIGN_OR_RETURN(image::JpegEncoder enc, image::JpegEncoder::Create());
    impl->encoders.push_back(std::move(enc));
  }
  const std::size_t px =
      static_cast<std::size_t>(format.width) * static_cast<std::size_t>(format.height);
  impl->slots = std::vector<Slot>(n_slots);
  for (std::size_t i = 0; i < n_slots; ++i) {
    impl->slots[i].raw.reserve(px * 3);
    if (impl->recording) impl->slots[i].jpeg.reserve(px);
    impl->slots[i].annotations.detections.reserve(64);
    (void)impl->free_q.TryPush(static_cast<int>(i));
  }
  impl->reorder.assign(n_slots, -1);
  impl->record_.detections.reserve(64);
  impl->cpu_encode = std::make_unique<std::atomic<std::int64_t>[]>(
      static_cast<std::size_t>(options.encoder_threads));

  Impl* p = impl.get();
  p->writer_thread = std::thread([p] { p->WriterLoop(); });
  for (int i = 0; i < n_encoders; ++i)
    p->encode_threads.emplace_back([p, i] { p->EncodeLoop(static_cast<std::size_t>(i)); });
  p->analyze_thread = std::thread([p] { p->AnalyzeLoop(); });
  p->capture_thread = std::thread([p] { p->CaptureLoop(); });
  return std::unique_ptr<CapturePipeline>(new CapturePipeline(std::move(impl)));
}

Result<std::unique_ptr<CapturePipeline>> CapturePipeline::StartLive(const hal::FrameFormat& format,
                                                                    const CaptureOptions& options,
                                                                    PipelineDeps deps) {
  SOI_RETURN_IF_ERROR(CheckStart(format, options, deps));
  const std::size_t cap = static_cast<std::size_t>(options.queue_capacity);
  const std::size_t n_slots = cap + 2;
  auto impl = std::make_unique<Impl>(n_slots, cap);
  impl->slots_wanted = n_slots;
  impl->recording = false;
  impl->options = options;
  impl->deps = std::move(deps);
  impl->clock = impl->deps.clock != nullptr ? impl->deps.clock : &SteadyClock::Instance();
  return Launch(std::move(impl), format);
}

CapturePipeline::CapturePipeline(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

CapturePipeline::~CapturePipeline() {
  (void)Stop();
}

Status CapturePipeline::Stop() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.stop_mu);
    if (m.stopped) return m.close_status;
    m.stopped = true;
    if (m.stop.reason == StopReason::kNone) {
      m.stop.reason = StopReason::kRequested;
      m.stop.message = "stop requested";
    }
  }
  m.accepting.store(false);
  if (m.capture_thread.joinable()) m.capture_thread.join();
  m.analyze_q.Close();
  m.encode_q.Close();
  if (m.analyze_thread.joinable()) m.analyze_thread.join();
  for (std::thread& t : m.encode_threads)
    if (t.joinable()) t.join();
  m.done_q.Close();
  if (m.writer_thread.joinable()) m.writer_thread.join();
  Status st;
  if (m.writer) {
    st = m.writer->Close();
    if (st.ok() && !m.first_error.ok()) st = m.first_error;
    m.committed.store(m.writer->committed_frames());
  }
  m.running.store(false);
  std::lock_guard lock(m.stop_mu);
  m.close_status = st;
  return st;
}

bool CapturePipeline::running() const {
  return impl_->running.load();
}

bool CapturePipeline::recording() const {
  return impl_->recording;
}

StopInfo CapturePipeline::stop_info() const {
  std::lock_guard lock(impl_->stop_mu);
  return impl_->stop;
}

const std::filesystem::path& CapturePipeline::dir() const {
  return impl_->dir;
}

CaptureCounters CapturePipeline::counters() const {
  const Impl& m = *impl_;
  CaptureCounters c;
  auto ld = [](const std::atomic<std::uint64_t>& a) { return a.load(std::memory_order_relaxed); };
  c.captured = ld(m.captured);
  c.analyzed = ld(m.analyzed);
  c.analyze_errors = ld(m.analyze_errors);
  c.encoded = ld(m.encoded);
  c.passed_through = ld(m.passed_through);
  c.written = ld(m.written);
  c.committed = ld(m.committed);
  c.not_recorded = ld(m.not_recorded);
  for (int i = 0; i < kDropReasonCount; ++i)
    c.dropped[i] = ld(m.dropped[static_cast<std::size_t>(i)]);
  c.camera_timeouts = ld(m.camera_timeouts);
  c.camera_errors = ld(m.camera_errors);
  c.buffer_growths = ld(m.buffer_growths);
  c.bytes_written = ld(m.bytes_written);
  c.disk_checks = ld(m.disk_checks);
  c.last_free_bytes = ld(m.last_free);
  c.analyze_queue_depth = m.analyze_q.size();
  c.encode_queue_depth = m.encode_q.size();
  c.reorder_depth = m.reorder_depth.load(std::memory_order_relaxed);
  c.slots_free = m.free_q.size();
  c.cpu.capture_ns = m.cpu_capture.load(std::memory_order_relaxed);
  c.cpu.analyze_ns = m.cpu_analyze.load(std::memory_order_relaxed);
  c.cpu.write_ns = m.cpu_write.load(std::memory_order_relaxed);
  for (int i = 0; i < m.options.encoder_threads; ++i)
    c.cpu.encode_ns += m.cpu_encode[static_cast<std::size_t>(i)].load(std::memory_order_relaxed);
  c.encode_ms_p50 = m.encode_hist.QuantileMs(0.50);
  c.encode_ms_p99 = m.encode_hist.QuantileMs(0.99);
  return c;
}

std::uint64_t CapturePipeline::taken_end() const {
  return impl_->taken_end.load(std::memory_order_acquire);
}

// Polls: a frame's trip ends on the writer thread (or is cut short on the capture thread), and
// a wait every few tens of microseconds costs less than a hook on each that only lockstep needs.
bool CapturePipeline::WaitTaken(std::uint64_t sequence_end,
                                std::chrono::nanoseconds timeout) const {
  const Impl& m = *impl_;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (sequence_end == 0 || !m.accepting.load(std::memory_order_relaxed)) return true;
    if (m.taken_end.load(std::memory_order_acquire) >= sequence_end &&
        m.free_q.size() == m.slots.size())
      return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
}

}  // namespace soi::cart::capture
