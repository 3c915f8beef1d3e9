// The cart's `sim` camera backend: a hal::CameraSource whose frames come from soi-sim's
// camera frame stream (docs/simulator.md "Camera frame stream") over the control socket and the
// shared-memory frame ring.
//
// Lifecycle (soi/common/hal/device.hpp): Configure connects to the simulator, claims its camera and
// maps the ring; Activate starts the stream in the negotiated format; Deactivate stops it (every
// lent frame is void); Cleanup disconnects. Frames are lent: CameraFrame::data points into the
// ring until Requeue(buffer_id), which hands the slot back by flipping its state word (no
// round trip). Holding every slot makes the simulator drop (and count) frames.
//
// Stamps are simulator time (in lockstep the cart's clock is the simulator's).
// Thread-safety: bound to one thread (the capture thread), like every Device.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/hal/camera_source.hpp"
#include "soi/proto/frame_ring.hpp"
#include "soi/proto/sim_link.hpp"

namespace soi::sim {

class SimCameraSource : public hal::CameraSource {
 public:
  // `oracle_intrinsics`: state the spec the simulator renders with as this camera's intrinsics (an
  // oracle no real camera offers; off, the camera states none, as a V4L2 camera does).
  explicit SimCameraSource(std::string socket_path,
                           std::chrono::milliseconds reply_timeout = std::chrono::seconds(10),
                           bool oracle_intrinsics = false);
  ~SimCameraSource() override;

  std::string name() const override { return "sim:camera@" + socket_path_; }

  // The simulator's size and rate; RGB24 unless GRAY8 is wanted. Call while inactive.
  Result<hal::FrameFormat> Negotiate(const hal::FrameFormat& wanted) override;
  // Takes effect at the next Activate.
  Status SetExposure(const hal::Exposure& exposure) override;
  Status Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) override;
  Status Requeue(int buffer_id) override;

  // The simulator's counters for this camera. The reply comes after every FrameReady event
  // pending for this connection, so a Dequeue after it sees every frame produced so far.
  Result<v1::sim::CameraStats> Stats();
  // Frames this backend skipped: a FrameReady whose slot no longer held that frame.
  std::uint64_t stale_notices() const { return stale_; }
  const v1::sim::CameraInfo& info() const { return info_; }
  // Nothing, unless built with oracle_intrinsics: then the spec the simulator renders with (its
  // CameraInfo), i.e. the true intrinsics, and every figure of a daemon relying on it is an
  // oracle figure on the intrinsics. A real cart gives camera.model (a calibration or the
  // mirror's nominal spec).
  std::optional<camera::CameraSpec> StatedIntrinsics() const override;
  // Oracle, for the hil tests that score the stream: the FrameReady of the last frame Dequeue
  // returned, with the simulator's true camera pose and renderer seed. No cart code reads it.
  const v1::sim::FrameReady& oracle_last_frame() const { return last_; }

 protected:
  Status OnConfigure() override;
  Status OnActivate() override;
  Status OnDeactivate() override;
  Status OnCleanup() override;

 private:
  // Moves FrameReady events from the client into pending_.
  Status Collect(std::chrono::milliseconds timeout);

  std::string socket_path_;
  std::chrono::milliseconds reply_timeout_;
  bool oracle_intrinsics_ = false;
  std::unique_ptr<SimLink> client_;
  FrameRingMapping ring_;
  v1::sim::CameraInfo info_;
  hal::FrameFormat format_;
  hal::Exposure exposure_;
  std::deque<v1::sim::FrameReady> pending_;
  v1::sim::FrameReady last_;
  std::vector<std::uint64_t> lent_;  // per slot: sequence + 1 while lent, else 0
  std::uint64_t stale_ = 0;
};

}  // namespace soi::sim
