// Options of the capture pipeline, and their YAML form (the daemon's `capture:` section):
//
//   capture:
//     jpeg_quality: 90          # 1 .. 100
//     encoder_threads: 2        # TurboJPEG encoders, one per thread
//     queue_capacity: 8         # frames per stage queue
//     disk_reserve_mb: 512      # stop the run before free space falls below this
//     disk_check_frames: 30     # check free space every N frames ...
//     disk_check_interval_s: 1  # ... or every T seconds, whichever comes first
//     segment_max_mb: 1024
//     durability: {every_frames: 1, every_ms: 0}
//
// Value type; thread-safe.
#pragma once

#include <cstdint>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/dataset/writer.hpp"

namespace soi::cart::capture {

struct CaptureOptions {
  int jpeg_quality = 90;
  int encoder_threads = 2;
  int queue_capacity = 8;
  std::uint64_t disk_reserve_bytes = std::uint64_t{512} << 20;
  int disk_check_frames = 30;
  std::int64_t disk_check_interval_ns = kNanosPerSecond;
  std::uint64_t segment_max_bytes = std::uint64_t{1} << 30;
  dataset::DurabilityPolicy durability;
  // How long one camera Dequeue waits; bounds how fast Stop() is noticed.
  std::int64_t dequeue_timeout_ns = 100 * kNanosPerMilli;
  // Consecutive camera errors (not timeouts) after which the run stops.
  int max_camera_errors = 10;
  // A dataset already in the directory is appended to (its torn tail trimmed first) instead of
  // refused: a resumed run continues its capture. Frame numbers continue after its last frame.
  bool append = false;

  // Ok, or InvalidArgument naming the field and its accepted range.
  Status Validate() const;
  // Reads the map `node` (ExpectMap first; every field optional); the errors land in the node's
  // Document, so check its status() afterwards.
  static CaptureOptions Parse(const config::Node& node);
};

}  // namespace soi::cart::capture
