// The wheel angles the control loop read from the drive, kept for the last few seconds so the
// tracking thread can ask what the wheels had turned at a frame's capture stamp (frames arrive
// a few tens of milliseconds after the control loop has moved on).
// Thread-safe: the control loop appends, the tracking thread and the API read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>

namespace soi::cart::daemon {

struct WheelAngles {
  std::int64_t stamp_ns = 0;
  double left_rad = 0;
  double right_rad = 0;
  std::int64_t left_counts = 0;
  std::int64_t right_counts = 0;
};

class OdometryHistory {
 public:
  explicit OdometryHistory(std::int64_t keep_ns = 5'000'000'000) : keep_ns_(keep_ns) {}

  // Samples must come in stamp order; an older one is ignored.
  void Add(const WheelAngles& sample);
  // Linear interpolation at `t_ns`; before the oldest kept sample: that sample; after the
  // newest: the newest (the wheels are assumed still since; `extrapolated` says so). Empty
  // history: nullopt.
  std::optional<WheelAngles> At(std::int64_t t_ns, bool* extrapolated = nullptr) const;
  std::optional<WheelAngles> Latest() const;
  std::size_t size() const;

 private:
  std::int64_t keep_ns_;
  mutable std::mutex mu_;
  std::deque<WheelAngles> samples_;
};

}  // namespace soi::cart::daemon
