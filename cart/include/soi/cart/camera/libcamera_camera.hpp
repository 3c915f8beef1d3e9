// The libcamera camera backend (libcamera 0.0.3 as Debian 12 ships it): the CameraManager, the
// camera named by LibcameraOptions::camera_id (or the first listed), one VideoRecording stream
// configured to the wanted size and MJPEG/YUYV (validate(); an Adjusted configuration is
// reported in warnings()), a FrameBufferAllocator, and one Request per buffer created once and
// reused (Request::reuse(ReuseBuffers)).
//
// libcamera completes requests on its own thread: the requestCompleted slot only pushes the
// request onto a bounded internal queue (at most one entry per request), which Dequeue waits
// on. Frames are lent views of the mmap'ed dmabuf planes until Requeue queues the request again.
// Frames whose FrameMetadata status is FrameError are requeued and counted in
// stats().dropped_error.
//
// Stamps: FrameMetadata::timestamp is CLOCK_MONOTONIC; as in the V4L2 backend, an offset to the
// injected clock is measured once at start and added to every stamp.
//
// Controls: AeEnable, ExposureTime (us) and AnalogueGain when the camera lists them; missing
// ones go to warnings(), not errors.
//
// Thread-safety: bound to the capture thread, like every Device; the internal queue is shared
// with libcamera's thread under a mutex.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "soi/cart/camera/camera_backend.hpp"
#include "soi/cart/camera/options.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/hal/camera_source.hpp"

namespace soi::cart::cameras {

class LibcameraCamera final : public CameraBackend {
 public:
  LibcameraCamera(LibcameraOptions options, Clock& clock);
  ~LibcameraCamera() override;

  std::string name() const override;

  Result<hal::FrameFormat> Negotiate(const hal::FrameFormat& wanted) override;
  // Takes effect with the next requests queued.
  Status SetExposure(const hal::Exposure& exposure) override;
  Status Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) override;
  Status Requeue(int buffer_id) override;

 protected:
  Status OnConfigure() override;
  Status OnActivate() override;
  Status OnDeactivate() override;
  Status OnCleanup() override;

 private:
  struct Impl;

  LibcameraOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace soi::cart::cameras
