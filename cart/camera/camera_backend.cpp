#include "soi/cart/camera/camera_backend.hpp"

#include <time.h>

#include <algorithm>
#include <utility>

namespace soi::cart::cameras {
namespace {

std::int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

}  // namespace

CameraBackend::CameraBackend(const StreamOptions& options, Clock& clock) : clock_(clock) {
  format_.width = options.width;
  format_.height = options.height;
  format_.pixel_format = options.pixel_format;
  format_.fps = options.fps;
  exposure_.automatic = options.auto_exposure;
  exposure_.exposure_us = options.exposure_us;
  exposure_.gain = options.gain;
}

void CameraBackend::Warn(std::string message) {
  if (std::find(warnings_.begin(), warnings_.end(), message) == warnings_.end())
    warnings_.push_back(std::move(message));
}

Status CameraBackend::CheckExposure(const hal::Exposure& exposure) const {
  if (!(exposure.exposure_us > 0) || !(exposure.gain > 0))
    return InvalidArgument(name() + ": exposure_us and gain must be > 0");
  return Status::Ok();
}

Status CameraBackend::CheckLent(const std::vector<bool>& lent, int buffer_id) const {
  if (buffer_id < 0 || static_cast<std::size_t>(buffer_id) >= lent.size() ||
      !lent[static_cast<std::size_t>(buffer_id)])
    return InvalidArgument(name() + ": buffer " + std::to_string(buffer_id) + " is not lent");
  return Status::Ok();
}

Status CameraBackend::NoFrameWithin(std::int64_t timeout_ns) const {
  return Status(StatusCode::kTimeout, name() + ": no frame within " +
                                          std::to_string(timeout_ns / kNanosPerMilli) + " ms");
}

std::int64_t CameraBackend::MeasureClockOffsetNs() const {
  const std::int64_t m0 = MonotonicNs();
  const std::int64_t c = clock_.NowNs();
  const std::int64_t m1 = MonotonicNs();
  return c - (m0 + (m1 - m0) / 2);
}

}  // namespace soi::cart::cameras
