// CameraSource: the catadioptric camera. Backends: V4L2 (mmap streaming, MJPEG or YUYV),
// libcamera, and the simulator's (frames ray-traced from the cart's true pose).
//
// Frames are lent, not copied: Dequeue hands out a view of a driver (or shared-memory) buffer,
// which stays valid until it is given back with Requeue. A backend has a fixed number of
// buffers; holding them all stalls capture, which the backend reports as a drop.
// Thread-safety: bound to the capture thread.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/hal/device.hpp"

namespace soi::hal {

enum class PixelFormat { kMjpeg, kYuyv, kRgb24, kGray8 };
std::string_view PixelFormatName(PixelFormat f);

struct FrameFormat {
  int width = 1024;
  int height = 1024;
  PixelFormat pixel_format = PixelFormat::kMjpeg;
  double fps = 15.0;
};

struct Exposure {
  bool automatic = true;
  double exposure_us = 10000;
  double gain = 1.0;
};

struct CameraFrame {
  std::uint64_t sequence = 0;  // the device's frame counter; gaps are drops
  std::int64_t stamp_ns = 0;   // capture time on the cart's clock
  FrameFormat format;
  Exposure exposure;                   // what the frame was taken with
  std::span<const std::uint8_t> data;  // valid until Requeue(buffer_id)
  int buffer_id = -1;
};

class CameraSource : public Device {
 public:
  // Picks the supported format nearest to `wanted` (call while inactive) and returns it.
  virtual Result<FrameFormat> Negotiate(const FrameFormat& wanted) = 0;
  virtual Status SetExposure(const Exposure& exposure) = 0;
  // Waits up to `timeout_ns` for the next frame; kTimeout when none came (a stalled camera).
  virtual Status Dequeue(std::int64_t timeout_ns, CameraFrame* frame) = 0;
  virtual Status Requeue(int buffer_id) = 0;

  // The intrinsics the device itself states (a camera module's datasheet or EEPROM, the
  // simulator's CameraInfo), valid once configured; nullopt (the default) when it states none.
  // A calibration in the daemon's config takes precedence.
  virtual std::optional<camera::CameraSpec> StatedIntrinsics() const { return std::nullopt; }
};

}  // namespace soi::hal
