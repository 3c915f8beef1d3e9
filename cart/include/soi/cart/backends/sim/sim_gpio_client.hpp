// The cart's `sim` GpioLines backend (config `gpio: {type: sim, socket: /run/soi-sim.sock}`):
// the simulator's GPIO bank (sim_devices.hpp) seen from soi-cartd, over soi-sim's control
// socket (proto/soi/v1/sim.proto). Injected faults (`failure estop press`, `failure bumper front
// hit`) and bumper contacts from the cart physics arrive as GpioEvents; outputs the cart writes
// show in the simulator's GetGpio.
//
// Lifecycle: Configure connects (its own SimLink: a client is bound to one thread) and
// subscribes to GPIO events; Activate reads the lines and queues the e-stop's level as the
// first event (edges from before are dropped); Deactivate switches every output off; Cleanup
// disconnects. The simulator already debounces (its lines are clean), so events pass through.
//
// Time: events and gamepad states carry simulator time. SimTimeMap carries it to the cart's
// clock: in lockstep the cart's clock follows simulator time (a ManualClock the daemon advances
// with StepTo), so stamps pass unchanged; in real time soi-sim's clock is the steady clock from
// its own start, so the map adds the offset between the cart's clock and the simulator's,
// measured at Configure from one Now round trip (error: half the round trip, well under 1 ms on
// a Unix socket).
//
// Thread-safety: bound to one thread (the control loop), like every Device.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/hal/gpio_lines.hpp"
#include "soi/proto/sim_link.hpp"

namespace soi::sim {

// Simulator time to the cart's clock (see above). A value type; not thread-safe.
class SimTimeMap {
 public:
  // Lockstep: identity. Real time: offset from the quickest of 16 Now() round trips against
  // `cart_clock` (the error is at most half that round trip); an offset within that round trip
  // of zero is zero (a cart clock that is the simulator's).
  static Result<SimTimeMap> Measure(SimLink& client, const Clock& cart_clock);
  std::int64_t ToCart(std::int64_t sim_ns) const { return sim_ns + offset_ns_; }
  std::int64_t offset_ns() const { return offset_ns_; }

 private:
  std::int64_t offset_ns_ = 0;
};

struct SimDeviceOptions {
  std::string socket = "/run/soi-sim.sock";  // soi-sim's --control path
  int reply_timeout_ms = 2000;
};

// Reads a `{type: sim, socket: ...}` section (the gpio or gamepad one); errors are recorded on
// the Document.
SimDeviceOptions ParseSimDeviceOptions(const config::Node& node);

class SimGpioClient final : public hal::GpioLines {
 public:
  SimGpioClient(SimDeviceOptions options, Clock& clock);
  ~SimGpioClient() override;

  std::string name() const override { return "sim:gpio@" + o_.socket; }

  // The simulator's current (logical) level: one round trip.
  Result<bool> ReadInput(hal::InputLine line) override;
  Status WriteOutput(hal::OutputLine line, bool on) override;
  // Waits up to `timeout_ns` of real time for events (the simulator sends them within its 5 ms
  // poll, and in lockstep before the StepTo reply that reaches them).
  Status WaitEvents(std::int64_t timeout_ns, std::vector<hal::GpioEvent>* events) override;

  const SimTimeMap& time_map() const { return map_; }

 protected:
  Status OnConfigure() override;
  Status OnActivate() override;
  Status OnDeactivate() override;
  Status OnCleanup() override;

 private:
  // Moves GPIO events from the client into queued_ (others are dropped: this connection asked
  // only for GPIO).
  Status Collect(std::chrono::milliseconds timeout);

  SimDeviceOptions o_;
  Clock& clock_;
  std::unique_ptr<SimLink> client_;
  SimTimeMap map_;
  std::deque<hal::GpioEvent> queued_;
  std::array<bool, 3> level_{};  // each input's level as last reported, by InputLine
};

}  // namespace soi::sim
