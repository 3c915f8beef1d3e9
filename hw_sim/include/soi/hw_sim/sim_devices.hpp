// Simulated GPIO lines and gamepad behind the cart's HAL interfaces.
//
// A SimGpioBank / SimGamepadState is the simulator's side: the world loop (bumpers from the cart
// physics), fault injection (e-stop pressed) and tests script the inputs and read the outputs
// (LED, beeper, fiducial lights). SimGpioLines / SimGamepad are the cart's side: HAL backends
// that read them. Events carry the simulator clock's time, so lockstep tests are exact.
// Thread-safe: the bank and pad state take a mutex; the HAL objects are bound to one thread
// like every Device.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/core/clock.hpp"
#include "soi/common/hal/gamepad.hpp"
#include "soi/common/hal/gpio_lines.hpp"

namespace soi::sim {

class SimGpioBank {
 public:
  explicit SimGpioBank(const Clock& clock) : clock_(clock) {}

  // Simulator side.
  void SetInput(hal::InputLine line, bool active);
  bool output(hal::OutputLine line) const;
  // How many times an output was switched on since the start (e.g. beeps).
  int output_rises(hal::OutputLine line) const;
  // GPIO line loss (`failure gpio lost`): the lines go away as an unplugged GPIO expander's do.
  // Every subscriber's handle dies and no new one opens until SetLost(false).
  void SetLost(bool lost);
  bool lost() const;

  // Cart side (SimGpioLines).
  bool input(hal::InputLine line) const;
  void SetOutput(hal::OutputLine line, bool on);
  // Takes the events queued since the last call for `subscriber` (each subscriber has its own
  // queue); waits up to `timeout_ns` of *real* time for one when none is queued.
  int Subscribe();
  // Stops queueing for `subscriber` and frees its queue (a control client went away).
  void Unsubscribe(int subscriber);
  std::vector<hal::GpioEvent> TakeEvents(int subscriber, std::int64_t timeout_ns);
  // Whether `subscriber`'s handle still works (false once the lines were lost).
  bool alive(int subscriber) const;

 private:
  const Clock& clock_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::array<bool, 3> inputs_{};
  std::array<bool, 3> outputs_{};
  std::array<int, 3> rises_{};
  bool lost_ = false;
  // Queues by subscriber id; a released id keeps no queue (nullopt) and is not reused.
  std::vector<std::optional<std::deque<hal::GpioEvent>>> queues_;
};

// HAL backend "sim" for GpioLines.
class SimGpioLines final : public hal::GpioLines {
 public:
  explicit SimGpioLines(std::shared_ptr<SimGpioBank> bank) : bank_(std::move(bank)) {}
  std::string name() const override { return "sim:gpio"; }
  Result<bool> ReadInput(hal::InputLine line) override;
  Status WriteOutput(hal::OutputLine line, bool on) override;
  Status WaitEvents(std::int64_t timeout_ns, std::vector<hal::GpioEvent>* events) override;

 protected:
  Status OnConfigure() override;
  Status OnActivate() override { return Status::Ok(); }
  Status OnDeactivate() override;
  Status OnCleanup() override { return Status::Ok(); }

 private:
  std::shared_ptr<SimGpioBank> bank_;
  int subscriber_ = -1;
};

class SimGamepadState {
 public:
  explicit SimGamepadState(const Clock& clock) : clock_(clock) {}
  void SetConnected(bool connected);
  void SetAxes(const std::array<double, 4>& axes);  // clamped to [-1, 1]
  void SetButtons(std::uint32_t buttons);
  void SetDeadman(bool held);
  hal::GamepadState Snapshot() const;

 private:
  const Clock& clock_;
  mutable std::mutex mu_;
  hal::GamepadState state_;
};

// HAL backend "sim" for Gamepad.
class SimGamepad final : public hal::Gamepad {
 public:
  explicit SimGamepad(std::shared_ptr<SimGamepadState> pad) : pad_(std::move(pad)) {}
  std::string name() const override { return "sim:gamepad"; }
  Status Poll(hal::GamepadState* state) override;

 protected:
  Status OnConfigure() override { return Status::Ok(); }
  Status OnActivate() override { return Status::Ok(); }
  Status OnDeactivate() override { return Status::Ok(); }
  Status OnCleanup() override { return Status::Ok(); }

 private:
  std::shared_ptr<SimGamepadState> pad_;
};

}  // namespace soi::sim
