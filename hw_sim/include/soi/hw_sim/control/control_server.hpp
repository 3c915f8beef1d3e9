// soi-sim's control socket (proto/soi/v1/sim.proto, docs/simulator.md): a Unix-domain
// SOCK_SEQPACKET listener, one protobuf message per packet. ControlDispatcher decodes and
// answers one request against the World (pure but for the world it acts on: the fuzzer drives
// it directly); ControlServer owns the socket and one thread that serves every connection.
//
// Thread-safety: ControlDispatcher is bound to the server thread; ControlServer's Start/Stop
// are called from one thread (the owner's).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/hw_sim/world/world.hpp"
#include "soi/proto/sim_packets.hpp"

namespace soi::sim {

class SceneRenderer;
class FrameStream;

// Largest image RenderAt makes (pixels per side).
inline constexpr int kMaxRenderSide = 4096;
// Largest simulator-time jump one StepTo/StepBy may ask for (a guard against a client that
// would hold the world for hours of physics).
inline constexpr std::int64_t kMaxStepNs = 3600 * kNanosPerSecond;

struct ControlReply {
  std::string bytes;  // a serialized soi.v1.sim.ServerMessage
  UniqueFd fd;        // attached shared memory, if any
  // A step: the events it made go out on every connection before this reply (sim.proto StepTo).
  bool events_for_all = false;
};

class ControlDispatcher {
 public:
  // `renderer` may be null (RenderAt then answers ERROR_CODE_UNSUPPORTED), so may `frames`
  // (the camera requests then answer ERROR_CODE_UNSUPPORTED). All must outlive the dispatcher.
  ControlDispatcher(World& world, const SceneRenderer* renderer, FrameStream* frames = nullptr)
      : world_(world), renderer_(renderer), frames_(frames) {}

  struct Connection {
    int gpio_subscriber = -1;  // SimGpioBank subscriber once subscribed
    bool camera = false;       // owns the camera frame stream (OpenCamera)
  };

  // Answers one packet (`full_size` is its real length; a longer packet than `packet` was
  // truncated). Never throws on bad input: errors come back in the reply.
  ControlReply Handle(Connection& conn, std::span<const std::uint8_t> packet,
                      std::size_t full_size);
  // Serialized Event messages for input changes queued for `conn` since the last call.
  std::vector<std::string> PendingEvents(Connection& conn);
  // Whether `conn` subscribed to GPIO lines that have since been lost.
  bool GpioGone(const Connection& conn) const;
  // Releases what `conn` holds in the world (its GPIO event queue) when its client goes away.
  void Release(Connection& conn);

 private:
  World& world_;
  const SceneRenderer* renderer_;
  FrameStream* frames_;
};

class ControlServer {
 public:
  ControlServer(World& world, const SceneRenderer* renderer, FrameStream* frames = nullptr);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Binds `path` (a stale socket file nobody listens on is replaced; a live one is an error:
  // another simulator owns it) and starts serving.
  Status Start(const std::string& path);
  // Stops serving, closes every connection, joins the thread and removes the socket file.
  void Stop();
  const std::string& path() const { return path_; }

 private:
  void Loop();

  ControlDispatcher dispatcher_;
  std::string path_;
  UniqueFd listen_;
  UniqueFd wake_;  // eventfd: Stop() wakes the poll
  std::thread thread_;
};

}  // namespace soi::sim
