// What the cart's real camera backends (V4L2, libcamera) share: the wanted format and exposure
// taken from StreamOptions, frame counters, warnings recorded once each, and the checks and
// messages every CameraSource call makes the same way.
//
// Thread-safety: bound to one thread (the capture thread), like every Device.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "soi/cart/camera/options.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/hal/camera_source.hpp"

namespace soi::cart::cameras {

struct CameraStats {
  std::uint64_t frames = 0;         // frames handed out by Dequeue
  std::uint64_t dropped_error = 0;  // buffers flagged as errors (requeued, not handed out)
  std::uint64_t sequence_gaps = 0;  // frames missing between consecutive sequence numbers (V4L2)
};

class CameraBackend : public hal::CameraSource {
 public:
  const hal::FrameFormat& format() const { return format_; }
  const CameraStats& stats() const { return stats_; }
  // Missing controls, an unsettable frame rate and adjusted formats, one line each.
  const std::vector<std::string>& warnings() const { return warnings_; }

 protected:
  // `clock` stamps every frame and must outlive the camera.
  CameraBackend(const StreamOptions& options, Clock& clock);

  // Adds `message` to warnings() unless it is there already.
  void Warn(std::string message);
  // SetExposure's precondition: kInvalidArgument unless exposure_us and gain are > 0.
  Status CheckExposure(const hal::Exposure& exposure) const;
  // Requeue's precondition: `buffer_id` indexes `lent` and is lent.
  Status CheckLent(const std::vector<bool>& lent, int buffer_id) const;
  // Dequeue's kTimeout.
  Status NoFrameWithin(std::int64_t timeout_ns) const;
  // clock.NowNs() - CLOCK_MONOTONIC, measured once: the clock read against the midpoint of two
  // monotonic reads around it.
  std::int64_t MeasureClockOffsetNs() const;

  Clock& clock_;
  hal::FrameFormat format_;
  hal::Exposure exposure_;  // wanted
  CameraStats stats_;
  std::vector<std::string> warnings_;
};

}  // namespace soi::cart::cameras
