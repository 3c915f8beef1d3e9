// The V4L2 camera backend (a UVC camera on the cart, or soi-sim through the V4L2 shim):
// VIDIOC_QUERYCAP, format negotiation (ENUM_FMT / ENUM_FRAMESIZES / TRY_FMT / S_FMT, MJPEG or
// YUYV at the nearest offered size), S_PARM for the frame rate, exposure and gain through the
// V4L2 controls, and mmap streaming (REQBUFS, QUERYBUF, mmap, QBUF, STREAMON, poll + DQBUF).
//
// Lifecycle: Configure opens the node, checks it is a capture + streaming device, negotiates the
// options' format and applies the exposure; Activate maps the buffers and starts streaming;
// Deactivate stops streaming and unmaps (every lent frame is void); Cleanup closes the node.
//
// Frames are lent views of the driver's mmap buffers until Requeue (QBUF). Sequence numbers are
// the driver's (widened past 2^32); a gap is a frame the driver dropped. Buffers the driver
// flags V4L2_BUF_FLAG_ERROR are requeued at once and counted in stats().dropped_error.
//
// Stamps: the driver stamps buffers on CLOCK_MONOTONIC (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC, what
// uvcvideo does). At STREAMON the backend measures offset = clock.NowNs() - CLOCK_MONOTONIC once
// and stamps each frame buffer_timestamp + offset, so frame intervals are the driver's exactly.
// With SteadyClock the offset is ~0 (steady_clock is CLOCK_MONOTONIC). A driver with another
// timestamp source gets clock.NowNs() at DQBUF instead.
//
// Exposure: V4L2_CID_EXPOSURE_AUTO (aperture priority, else auto / manual),
// V4L2_CID_EXPOSURE_ABSOLUTE in 100 us units, V4L2_CID_GAIN in device units where gain 1.0 is
// the control's default value (UVC devices default to unity gain). A control the device lacks
// is reported in warnings(), not an error.
//
// Thread-safety: bound to one thread (the capture thread), like every Device.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "soi/cart/camera/camera_backend.hpp"
#include "soi/cart/camera/options.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/hal/camera_source.hpp"

namespace soi::cart::cameras {

struct FrameSize {
  int width = 0;
  int height = 0;
  bool operator==(const FrameSize&) const = default;
};

// The offered size nearest to the wanted one (least |dw| + |dh|; ties go to the larger size);
// nullopt when none is offered.
std::optional<FrameSize> NearestFrameSize(std::span<const FrameSize> offered, FrameSize wanted);

class V4l2Camera final : public CameraBackend {
 public:
  V4l2Camera(V4l2Options options, Clock& clock);
  ~V4l2Camera() override;

  std::string name() const override { return "v4l2:" + options_.device; }

  Result<hal::FrameFormat> Negotiate(const hal::FrameFormat& wanted) override;
  // Applied at once when configured (V4L2 controls change while streaming), else at Configure.
  Status SetExposure(const hal::Exposure& exposure) override;
  Status Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) override;
  Status Requeue(int buffer_id) override;

  const V4l2Options& options() const { return options_; }
  // The driver and card names from VIDIOC_QUERYCAP (after Configure).
  const std::string& driver() const { return driver_; }
  const std::string& card() const { return card_; }

 protected:
  Status OnConfigure() override;
  Status OnActivate() override;
  Status OnDeactivate() override;
  Status OnCleanup() override;

 private:
  struct Impl;
  Result<hal::FrameFormat> DoNegotiate(const hal::FrameFormat& wanted);
  Status ApplyExposure();

  V4l2Options options_;
  hal::Exposure applied_;  // read back from the device
  std::string driver_, card_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace soi::cart::cameras
