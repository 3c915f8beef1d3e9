// Control-socket requests come from any local process: every byte string must be answered with
// a well-formed ServerMessage (an error for malformed input) and never crash the simulator.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <span>

#include "soi/hw_sim/control/control_server.hpp"
#include "soi/v1/sim.pb.h"

namespace {

soi::sim::World& FuzzWorld() {
  static std::unique_ptr<soi::sim::World> world = [] {
    auto scene = soi::scene::ParseScene(R"(
format_version: 1
materials:
  white: {diffuse: [1, 1, 1]}
rooms:
  - floor: [[0, 0], [4, 0], [4, 3], [0, 3]]
    walls: {height: 2.5, material: white}
    floor_material: white
    ceiling_material: white
)",
                                        "fuzz.yaml", false);
    if (!scene.ok()) std::abort();
    soi::sim::WorldOptions o;
    o.lockstep = true;
    auto w = soi::sim::World::Create(scene.value(), o);
    if (!w.ok()) std::abort();
    // Power loss must not end the fuzzer: record it only.
    w.value()->SetPowerLossHandler([](const std::vector<int>&) {});
    return std::move(w).value();
  }();
  return *world;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  soi::sim::ControlDispatcher dispatcher(FuzzWorld(), nullptr);
  soi::sim::ControlDispatcher::Connection conn;
  // Keep each input's simulated time short: a step of up to an hour of physics is valid but
  // takes seconds; longer and negative ones are still fed (they are refused without physics).
  soi::v1::sim::ClientMessage probe;
  if (probe.ParseFromArray(data, static_cast<int>(size))) {
    const std::int64_t now = FuzzWorld().now_ns();
    const std::int64_t jump = probe.has_step_by()   ? probe.step_by().dt_ns()
                              : probe.has_step_to() ? probe.step_to().t_ns() - now
                                                    : 0;
    if (jump > soi::kNanosPerSecond && jump <= soi::sim::kMaxStepNs) return 0;
  }
  const soi::sim::ControlReply r =
      dispatcher.Handle(conn, std::span<const std::uint8_t>(data, size), size);
  soi::v1::sim::ServerMessage m;
  if (!m.ParseFromString(r.bytes) || !m.has_response()) std::abort();
  (void)dispatcher.PendingEvents(conn);
  return 0;
}
