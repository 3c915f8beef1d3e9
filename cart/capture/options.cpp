#include "soi/cart/capture/options.hpp"

#include <string>

namespace soi::cart::capture {

Status CaptureOptions::Validate() const {
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return InvalidArgument("jpeg_quality: expected 1 .. 100, got " + std::to_string(jpeg_quality));
  if (encoder_threads < 1 || encoder_threads > 64) {
    return InvalidArgument("encoder_threads: expected 1 .. 64, got " +
                           std::to_string(encoder_threads));
  }
  if (queue_capacity < 1 || queue_capacity > 1024) {
    return InvalidArgument("queue_capacity: expected 1 .. 1024, got " +
                           std::to_string(queue_capacity));
  }
  if (disk_check_frames < 1) {
    return InvalidArgument("disk_check_frames: expected >= 1, got " +
                           std::to_string(disk_check_frames));
  }
  if (disk_check_interval_ns <= 0) return InvalidArgument("disk_check_interval: expected > 0");
  if (segment_max_bytes < (std::uint64_t{1} << 20))
    return InvalidArgument("segment_max_bytes: expected at least 1 MiB");
  if (dequeue_timeout_ns <= 0) return InvalidArgument("dequeue_timeout: expected > 0");
  if (max_camera_errors < 1) return InvalidArgument("max_camera_errors: expected >= 1");
  return Status::Ok();
}

CaptureOptions CaptureOptions::Parse(const config::Node& node) {
  CaptureOptions o;
  if (!node.defined() || node.IsNull()) return o;
  if (!node.ExpectMap({"jpeg_quality", "encoder_threads", "queue_capacity", "disk_reserve_mb",
                       "disk_check_frames", "disk_check_interval_s", "segment_max_mb",
                       "durability"}))
    return o;
  o.jpeg_quality = static_cast<int>(node.Integer("jpeg_quality", 1, 100, o.jpeg_quality));
  o.encoder_threads = static_cast<int>(node.Integer("encoder_threads", 1, 64, o.encoder_threads));
  o.queue_capacity = static_cast<int>(node.Integer("queue_capacity", 1, 1024, o.queue_capacity));
  o.disk_reserve_bytes =
      static_cast<std::uint64_t>(node.Integer("disk_reserve_mb", 0, std::int64_t{1} << 30, 512))
      << 20;
  o.disk_check_frames =
      static_cast<int>(node.Integer("disk_check_frames", 1, 1'000'000, o.disk_check_frames));
  o.disk_check_interval_ns = static_cast<std::int64_t>(
      node.Number("disk_check_interval_s", config::NumberSpec::Range(0.001, 3600, "seconds"), 1.0) *
      1e9);
  o.segment_max_bytes =
      static_cast<std::uint64_t>(node.Integer("segment_max_mb", 1, std::int64_t{1} << 20, 1024))
      << 20;
  const config::Node d = node["durability"];
  if (d.defined() && !d.IsNull() && d.ExpectMap({"every_frames", "every_ms"})) {
    o.durability.every_frames =
        static_cast<std::uint32_t>(d.Integer("every_frames", 0, 1'000'000, 1));
    o.durability.every_interval = std::chrono::milliseconds(d.Integer("every_ms", 0, 3'600'000, 0));
  }
  return o;
}

}  // namespace soi::cart::capture
