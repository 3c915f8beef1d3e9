// soi-sim's whole control socket for the simulator's own tools and the tests: the device side
// (SimLink, soi/proto/sim_link.hpp) plus what only a simulator has: its true state (TruthAt),
// images rendered from any pose (RenderAt), fault injection and the simulated gamepad's inputs.
// Truth is for scoring; nothing on the estimation path links this class
// (docs/architecture.md, Truth).
//
// Not thread-safe: one thread uses a client (open another for another thread).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/proto/sim_link.hpp"

namespace soi::sim {

struct SimTruth {
  std::int64_t t_ns = 0;
  geom::SE2d cart;
  geom::SE3d camera;
  double left_rpm = 0, right_rpm = 0;
  std::int64_t drive_stop_command_ns = 0;  // see TruthPose in sim.proto
};

class SimClient : public SimLink {
 public:
  // Connects and says Hello (refused when the protocol versions differ).
  static Result<std::unique_ptr<SimClient>> Connect(
      const std::string& path, const std::string& client_name = "soi",
      std::chrono::milliseconds reply_timeout = std::chrono::milliseconds(10000));

  // Lockstep only; return the time reached.
  Result<std::int64_t> StepTo(std::int64_t t_ns);
  Result<std::int64_t> StepBy(std::int64_t dt_ns);
  Result<SimTruth> TruthAt(std::int64_t t_ns);
  Result<SimTruth> TruthNow();
  Status InjectFault(const std::string& text);
  Status SetGamepad(const v1::sim::SetGamepad& state);
  // An RGB8 image of the scene seen by `spec` at `T_world_camera`.
  Result<image::Image> RenderAt(const camera::CameraSpec& spec, const geom::SE3d& T_world_camera,
                                std::uint64_t seed = 0);
  // The same with the renderer's sensor options (noise, vignetting, samples, gain, shutter), e.g.
  // the CameraInfo's `render` with a frame's gain and shutter, to reproduce a stream frame.
  Result<image::Image> RenderAt(const camera::CameraSpec& spec, const geom::SE3d& T_world_camera,
                                std::uint64_t seed, const v1::sim::RenderSettings& settings);

 private:
  friend class SimLink;
  SimClient(UniqueFd fd, std::chrono::milliseconds timeout) : SimLink(std::move(fd), timeout) {}
};

}  // namespace soi::sim
