// CapturePipeline: camera -> bounded queues -> tracker stage and JPEG encoder pool -> dataset
// writer (docs/architecture.md, "Data flow of a frame" and "Errors and validation").
//
//   capture thread --slot--> analyze queue --> analyzer thread (gray, FrameAnalyzer) --+
//        |         \-slot--> encode queue  --> encoder pool (TurboJPEG, one per thread) -+-->
//        |                                                                              |
//        +<------------------- free slots <--- writer thread (reorder, DatasetWriter) <-+
//
// The capture thread Dequeues a lent camera frame, copies it into a preallocated slot and
// Requeues the camera buffer at once (so the camera never waits on the pipeline), then hands the
// slot to the analyzer and to the encoder pool, which work on it in parallel. The writer appends
// frames in capture order through a reorder buffer. Nothing allocates per frame once the slots
// have grown to the frame size (they are sized from the negotiated format at Start).
//
// Back-pressure: the capture thread never blocks on a queue. When no slot is free, the
// analyzer's queue is full or the encoders' queue is full, the frame is dropped and counted by
// reason. Sequence gaps from the camera are counted as camera drops. Every frame's fate is
// counted: after Stop(), captured == written + dropped (all reasons but kCameraGap, which counts
// frames the camera lost before we saw them).
//
// MJPEG frames are stored as they came (no re-encoding); the analyzer decodes them to gray once.
// RGB24, GRAY8 and YUYV frames are encoded at the configured quality.
//
// Disk: every disk_check_frames frames or disk_check_interval, the writer asks for the free
// space of the dataset directory (statvfs, or an injected function); below the reserve the
// pipeline stops accepting frames, writes what is in flight, commits, and reports the stop
// through the stop callback. A write error (ENOSPC included) is handled the same way; committed
// frames are never lost (DatasetWriter rolls a failed append back).
//
// Live (non-recording) mode, StartLive: the same capture and analyzer threads without the
// encoder pool, the dataset or the disk checks, for the live pose and the preview while no run
// records (the daemon streams the camera at all times). Analyzed frames are counted as
// not_recorded; after Stop(), captured == not_recorded + dropped.
//
// Preview: with deps.preview set, the analyzer thread offers every frame's gray pixels to the
// PreviewEncoder (which takes one a few times a second and copies only that one); the capture
// thread never touches it, and what is written is the same with or without it.
//
// Thread-safety: Start/Stop from one thread (the daemon's); counters(), running() and
// stop_info() from any thread. The stop callback runs on the writer thread (or the capture thread
// for camera failures) once per pipeline; it must not call Stop() (post it to the daemon's loop).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "soi/cart/capture/analyzer.hpp"
#include "soi/cart/capture/options.hpp"
#include "soi/cart/capture/preview.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/dataset/file_layer.hpp"
#include "soi/common/dataset/metadata.hpp"
#include "soi/common/hal/camera_source.hpp"

namespace soi::cart::capture {

enum class DropReason {
  kNoFreeBuffer,    // every slot is in flight (the writer or the disk is behind): queue full
  kAnalyzerBehind,  // the analyzer's queue is full
  kEncoderBehind,   // the encoders' queue is full
  kCameraGap,       // the camera's sequence jumped: frames it lost (not in `captured`)
  kBadFrame,        // size does not match the format, or an MJPEG frame does not decode
  kEncodeFailed,    // TurboJPEG refused the frame
  kWriteFailed,     // the dataset append failed (disk full, I/O error)
  kStopping,        // in flight when the pipeline stopped on an error
};
inline constexpr int kDropReasonCount = 8;
std::string_view DropReasonName(DropReason r);

enum class StopReason {
  kNone,
  kRequested,    // Stop() was called
  kDiskReserve,  // free space fell below the reserve
  kDiskFull,     // an append failed with ENOSPC / EFBIG / EDQUOT
  kWriteError,   // another dataset write error
  kCameraError,  // the camera kept failing
};
std::string_view StopReasonName(StopReason r);

struct StopInfo {
  StopReason reason = StopReason::kNone;
  std::string message;  // names the directory, the frame and what failed
};

// Returns the bytes available to the capture in `dir`, or an error.
using FreeSpaceFn = std::function<Result<std::uint64_t>(const std::filesystem::path& dir)>;
// statvfs(dir): f_bavail * f_frsize.
Result<std::uint64_t> StatvfsFreeSpace(const std::filesystem::path& dir);

struct StageCpu {
  std::int64_t capture_ns = 0;
  std::int64_t analyze_ns = 0;
  std::int64_t encode_ns = 0;  // all encoder threads together
  std::int64_t write_ns = 0;
};

struct CaptureCounters {
  std::uint64_t captured = 0;  // frames dequeued from the camera
  std::uint64_t analyzed = 0;
  std::uint64_t analyze_errors = 0;
  std::uint64_t encoded = 0;  // includes MJPEG frames passed through
  std::uint64_t passed_through = 0;
  std::uint64_t written = 0;
  std::uint64_t committed = 0;     // durable in the dataset
  std::uint64_t not_recorded = 0;  // live mode: analyzed, never meant to be written
  std::uint64_t dropped[kDropReasonCount] = {};
  std::uint64_t camera_timeouts = 0;
  std::uint64_t camera_errors = 0;
  std::uint64_t buffer_growths = 0;  // a slot had to grow (frame larger than negotiated)
  std::uint64_t bytes_written = 0;   // JPEG bytes appended
  std::uint64_t disk_checks = 0;
  std::uint64_t last_free_bytes = 0;
  std::size_t analyze_queue_depth = 0;
  std::size_t encode_queue_depth = 0;
  std::size_t reorder_depth = 0;
  std::size_t slots_free = 0;
  StageCpu cpu;
  // Encode time per frame, from a 0.1 ms histogram.
  double encode_ms_p50 = 0;
  double encode_ms_p99 = 0;

  std::uint64_t dropped_total() const;  // every reason but kCameraGap
  std::uint64_t drops(DropReason r) const { return dropped[static_cast<int>(r)]; }
};

struct PipelineDeps {
  hal::CameraSource* camera = nullptr;  // active; borrowed; used only by the capture thread
  FrameAnalyzer* analyzer = nullptr;    // optional; borrowed
  PoseProvider* poses = nullptr;        // optional; borrowed
  const Clock* clock = nullptr;         // for the disk-check interval; SteadyClock if null
  FreeSpaceFn free_space;               // StatvfsFreeSpace if empty
  std::function<void(const StopInfo&)> on_stop;  // see the file comment
  PreviewEncoder* preview = nullptr;    // optional; borrowed; offered frames by the analyzer
  dataset::FileLayer* files = nullptr;  // the dataset's file system; the real one if null
};

class CapturePipeline {
 public:
  // Creates the dataset in `dir` (DatasetWriter::Create), sizes the slots for `format` (the
  // negotiated one) and starts the threads. Fails on invalid options, a missing camera or a
  // dataset that cannot be created, naming which.
  static Result<std::unique_ptr<CapturePipeline>> Start(const std::filesystem::path& dir,
                                                        const dataset::Metadata& metadata,
                                                        const hal::FrameFormat& format,
                                                        const CaptureOptions& options,
                                                        PipelineDeps deps);
  // The live (non-recording) mode: camera and analyzer (and preview) only; no dataset, no
  // encoders, no disk checks. Fails on invalid options or a missing camera.
  static Result<std::unique_ptr<CapturePipeline>> StartLive(const hal::FrameFormat& format,
                                                            const CaptureOptions& options,
                                                            PipelineDeps deps);
  ~CapturePipeline();  // Stop()s
  CapturePipeline(const CapturePipeline&) = delete;
  CapturePipeline& operator=(const CapturePipeline&) = delete;

  // Stops taking frames, drains every queue, writes and commits what was accepted, closes the
  // dataset. Returns the first error the dataset saw (the run's stop reason is stop_info()).
  // Idempotent.
  Status Stop();

  bool running() const;
  bool recording() const;  // false in the live mode
  CaptureCounters counters() const;
  // Why the pipeline stopped (kNone while running).
  StopInfo stop_info() const;
  // Lockstep (cart/include/soi/cart/daemon/lockstep_clock.hpp): waits in real time, up to
  // `timeout`, until the camera has handed over a frame of sequence sequence_end - 1 or later
  // and no frame is in the pipeline (every slot free: written, analyzed in the live mode, or
  // dropped). True at once when sequence_end is 0 or the pipeline takes no more frames; false
  // on the timeout.
  bool WaitTaken(std::uint64_t sequence_end, std::chrono::nanoseconds timeout) const;
  // One past the sequence of the newest frame the camera handed over (0 before any).
  std::uint64_t taken_end() const;
  const std::filesystem::path& dir() const;  // empty in the live mode

  struct Impl;

 private:
  explicit CapturePipeline(std::unique_ptr<Impl> impl);
  // Sizes the slots, makes the codecs and starts the threads (both modes).
  static Result<std::unique_ptr<CapturePipeline>> Launch(std::unique_ptr<Impl> impl,
                                                         const hal::FrameFormat& format);
  std::unique_ptr<Impl> impl_;
};

}  // namespace soi::cart::capture
