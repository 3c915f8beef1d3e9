// Hardware abstraction of the cart (docs/architecture.md, "Devices and the simulator"): one small
// interface per device kind, each with a lifecycle and cyclic calls that return a Status and never
// throw.
//
// Lifecycle (after ros2_control's hardware components):
//
//   kUnconfigured --Configure--> kInactive --Activate--> kActive
//        ^                          |  ^                    |
//        +--------Cleanup-----------+  +-----Deactivate-----+
//
// Configure opens the device and checks it is the expected one (a backend that cannot open
// says which device and why); Activate starts it (streaming, enabled outputs); Deactivate
// brings it to its safe state (motors stopped and disabled, outputs off, streams stopped).
// Any failed transition leaves the device in kError, from which only Cleanup leads out.
//
// The transitions are non-virtual so every backend follows the same state machine; backends
// implement the On* hooks. Thread-safety: a Device is bound to one thread (the cart's control
// loop or the device's own capture thread) unless the subclass says otherwise.
#pragma once

#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"

namespace soi::hal {

enum class DeviceState { kUnconfigured, kInactive, kActive, kError };

std::string_view DeviceStateName(DeviceState s);

class Device {
 public:
  virtual ~Device() = default;
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  // "<backend>:<device>", e.g. "zlac8015d:/dev/ttyUSB0@1", for logs and error messages.
  virtual std::string name() const = 0;

  Status Configure();
  Status Activate();
  Status Deactivate();
  Status Cleanup();
  DeviceState state() const { return state_; }
  bool active() const { return state_ == DeviceState::kActive; }

 protected:
  Device() = default;
  virtual Status OnConfigure() = 0;
  virtual Status OnActivate() = 0;
  virtual Status OnDeactivate() = 0;
  virtual Status OnCleanup() = 0;
  // For cyclic calls: kFailedPrecondition naming the device when it is not active.
  Status RequireActive(std::string_view call) const;

 private:
  Status Transition(DeviceState from, DeviceState to, Status (Device::*hook)(), const char* what);
  DeviceState state_ = DeviceState::kUnconfigured;
};

}  // namespace soi::hal
