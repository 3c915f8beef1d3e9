// The device side of soi-sim's control socket (proto/soi/v1/sim.proto): what the cart's `sim`
// backends (cart/backends/sim), the V4L2 shim and every other client link. It carries only what
// a real device would tell a real cart: the clock, GPIO lines, the gamepad, the camera frame
// stream, the disk state, and in lockstep the clock's advance (a lockstep cart conducts the
// simulator's time as a real cart lives in real time). The simulator's truth, its renderer from
// any pose and fault injection are on hw_sim's SimClient (soi/hw_sim/sim_client.hpp), which
// derives from this class and which nothing on the cart links (docs/architecture.md, Truth).
//
// Each call sends one request and waits for its reply; events that arrive meanwhile are queued
// for TakeEvents. Not thread-safe: one thread uses a link (open another for another thread).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/proto/sim_packets.hpp"
#include "soi/v1/sim.pb.h"

namespace soi::sim {

struct SimHello {
  std::string scene_name;
  bool lockstep = false;
  std::int64_t physics_tick_ns = 0;
  int drive_slave_id = 1;
  std::vector<int> drive_slave_ids;  // every drive on the bus, the cart's first
};

// The Status of a reply's error field, `what` naming the request.
Status FromError(const v1::sim::Error& e, const char* what);

class SimLink {
 public:
  // Connects and says Hello (refused when the protocol versions differ).
  static Result<std::unique_ptr<SimLink>> Connect(
      const std::string& path, const std::string& client_name = "soi",
      std::chrono::milliseconds reply_timeout = std::chrono::milliseconds(10000));
  virtual ~SimLink() = default;
  SimLink(const SimLink&) = delete;
  SimLink& operator=(const SimLink&) = delete;

  const SimHello& hello() const { return hello_; }

  Result<std::int64_t> Now();
  // Lockstep only (hello().lockstep): moves the simulator's time to `t_ns` (no-op when not
  // later); the reply comes once the world is there and every event up to then was sent.
  Result<v1::sim::Time> AdvanceTo(std::int64_t t_ns);
  Result<v1::sim::GpioState> GetGpio();
  Status SetGpioOutput(v1::sim::OutputLine line, bool on);
  Status SubscribeGpio();
  Result<v1::sim::GamepadState> GetGamepad();
  Result<bool> DiskFull();
  Status RegisterCart(int pid);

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

 protected:
  SimLink(UniqueFd fd, std::chrono::milliseconds timeout) : fd_(std::move(fd)), timeout_(timeout) {}
  // Connects a T (SimLink or a class derived from it, which befriends SimLink) and says Hello.
  template <class T>
  static Result<std::unique_ptr<T>> ConnectAs(const std::string& path,
                                              const std::string& client_name,
                                              std::chrono::milliseconds reply_timeout) {
    SOI_ASSIGN_OR_RETURN(UniqueFd fd, ConnectSeqPacket(path, "simulator control socket"));
    std::unique_ptr<T> c(new T(std::move(fd), reply_timeout));
    SOI_RETURN_IF_ERROR(c->SayHello(client_name));
    return c;
  }

 private:
  Status SayHello(const std::string& client_name);
  // Reads one server message; false on timeout.
  Result<bool> ReadOne(int timeout_ms, v1::sim::ServerMessage* m, UniqueFd* fd);

  UniqueFd fd_;
  std::chrono::milliseconds timeout_;
  std::uint64_t next_id_ = 1;
  SimHello hello_;
  std::deque<v1::sim::Event> events_;
};

}  // namespace soi::sim
