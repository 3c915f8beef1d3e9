// Client of soi-sim's control socket (proto/soi/v1/sim.proto): what the cart's `sim` backends
// and the tests link. Each call sends one request and waits for its reply; events that arrive
// meanwhile are queued for TakeEvents.
//
// Not thread-safe: one thread uses a client (open another for another thread).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/hw_sim/control/packet_socket.hpp"
#include "soi/v1/sim.pb.h"

namespace soi::sim {

struct SimHello {
  std::string scene_name;
  bool lockstep = false;
  std::int64_t physics_tick_ns = 0;
  int drive_slave_id = 1;
  std::vector<int> drive_slave_ids;  // every drive on the bus, the cart's first
};

struct SimTruth {
  std::int64_t t_ns = 0;
  geom::SE2d cart;
  geom::SE3d camera;
  double left_rpm = 0, right_rpm = 0;
  std::int64_t drive_stop_command_ns = 0;  // see TruthPose in sim.proto
};

class SimClient {
 public:
  // Connects and says Hello (refused when the protocol versions differ).
  static Result<std::unique_ptr<SimClient>> Connect(
      const std::string& path, const std::string& client_name = "soi",
      std::chrono::milliseconds reply_timeout = std::chrono::milliseconds(10000));

  const SimHello& hello() const { return hello_; }

  Result<std::int64_t> Now();
  // Lockstep only; return the time reached.
  Result<std::int64_t> StepTo(std::int64_t t_ns);
  Result<std::int64_t> StepBy(std::int64_t dt_ns);
  Result<SimTruth> TruthAt(std::int64_t t_ns);
  Result<SimTruth> TruthNow();
  Status InjectFault(const std::string& text);
  Result<v1::sim::GpioState> GetGpio();
  Status SetGpioOutput(v1::sim::OutputLine line, bool on);
  Status SubscribeGpio();
  Status SetGamepad(const v1::sim::SetGamepad& state);
  Result<v1::sim::GamepadState> GetGamepad();
  Result<bool> DiskFull();
  Status RegisterCart(int pid);
  // An RGB8 image of the scene seen by `spec` at `T_world_camera`.
  Result<image::Image> RenderAt(const camera::CameraSpec& spec, const geom::SE3d& T_world_camera,
                                std::uint64_t seed = 0);
  // The same with the renderer's sensor options (noise, vignetting, samples, gain, shutter), e.g.
  // the CameraInfo's `render` with a frame's gain and shutter, to reproduce a stream frame.
  Result<image::Image> RenderAt(const camera::CameraSpec& spec, const geom::SE3d& T_world_camera,
                                std::uint64_t seed, const v1::sim::RenderSettings& settings);

  // The camera frame stream (docs/simulator.md "Camera frame stream"). OpenCamera claims the
  // camera for this connection and returns the ring's memfd in `ring`; FrameReady events then
  // arrive (TakeEvents) while the stream runs.
  Result<v1::sim::CameraInfo> OpenCamera(UniqueFd* ring);
  Status StartCamera(v1::sim::CameraPixelFormat format, double exposure_us = 0, double gain = 0);
  Status StopCamera();
  Status ReleaseFrame(std::uint32_t slot, std::uint64_t sequence);
  Result<v1::sim::CameraStats> GetCameraStats();

  // Events received so far, waiting up to `timeout` for one when none is queued.
  Result<std::vector<v1::sim::Event>> TakeEvents(std::chrono::milliseconds timeout);

  // Sends raw bytes as one packet and returns the reply (for protocol tests).
  Result<v1::sim::Response> CallRaw(const std::string& bytes, UniqueFd* fd = nullptr);
  Result<v1::sim::Response> Call(v1::sim::ClientMessage& request, UniqueFd* fd = nullptr);

 private:
  SimClient(UniqueFd fd, std::chrono::milliseconds timeout)
      : fd_(std::move(fd)), timeout_(timeout) {}
  // Reads one server message; false on timeout.
  Result<bool> ReadOne(int timeout_ms, v1::sim::ServerMessage* m, UniqueFd* fd);

  UniqueFd fd_;
  std::chrono::milliseconds timeout_;
  std::uint64_t next_id_ = 1;
  SimHello hello_;
  std::deque<v1::sim::Event> events_;
};

}  // namespace soi::sim
