// The cart's `sim` Gamepad backend (config `gamepad: {type: sim, socket: /run/soi-sim.sock}`):
// the simulator's gamepad (what tests and the console script with SetGamepad) seen from
// soi-cartd over soi-sim's control socket. Poll is one GetGamepad round trip; the state is
// passed as the simulator holds it (sticks already in [-1, 1], the deadman as set), with its
// stamp carried to the cart's clock by SimTimeMap (sim_gpio_client.hpp). A pad set
// disconnected reports connected = false, not an error; a simulator that went away is
// kUnavailable.
//
// Thread-safety: bound to one thread (the control loop), like every Device.
#pragma once

#include <memory>
#include <string>

#include "soi/cart/backends/sim/sim_gpio_client.hpp"
#include "soi/common/hal/gamepad.hpp"

namespace soi::sim {

class SimGamepadClient final : public hal::Gamepad {
 public:
  SimGamepadClient(SimDeviceOptions options, Clock& clock);
  ~SimGamepadClient() override;

  std::string name() const override { return "sim:gamepad@" + o_.socket; }
  Status Poll(hal::GamepadState* state) override;

 protected:
  Status OnConfigure() override;
  Status OnActivate() override { return Status::Ok(); }
  Status OnDeactivate() override { return Status::Ok(); }
  Status OnCleanup() override;

 private:
  SimDeviceOptions o_;
  Clock& clock_;
  std::unique_ptr<SimLink> client_;
  SimTimeMap map_;
};

}  // namespace soi::sim
