#include "soi/hw_sim/sim_devices.hpp"

#include <algorithm>
#include <chrono>

namespace soi::sim {

using hal::GpioEvent;
using hal::InputLine;
using hal::OutputLine;

namespace {
size_t Index(InputLine l) {
  return static_cast<size_t>(l);
}
size_t Index(OutputLine l) {
  return static_cast<size_t>(l);
}
}  // namespace

void SimGpioBank::SetInput(InputLine line, bool active) {
  {
    std::lock_guard lock(mu_);
    if (inputs_[Index(line)] == active) return;
    inputs_[Index(line)] = active;
    const GpioEvent e{line, active, clock_.NowNs()};
    for (auto& q : queues_) {
      if (q) q->push_back(e);
    }
  }
  cv_.notify_all();
}

bool SimGpioBank::input(InputLine line) const {
  std::lock_guard lock(mu_);
  return inputs_[Index(line)];
}

bool SimGpioBank::output(OutputLine line) const {
  std::lock_guard lock(mu_);
  return outputs_[Index(line)];
}

int SimGpioBank::output_rises(OutputLine line) const {
  std::lock_guard lock(mu_);
  return rises_[Index(line)];
}

void SimGpioBank::SetOutput(OutputLine line, bool on) {
  std::lock_guard lock(mu_);
  if (on && !outputs_[Index(line)]) ++rises_[Index(line)];
  outputs_[Index(line)] = on;
}

void SimGpioBank::SetLost(bool lost) {
  {
    std::lock_guard lock(mu_);
    lost_ = lost;
    if (lost)
      for (auto& q : queues_) q.reset();
  }
  cv_.notify_all();
}

bool SimGpioBank::lost() const {
  std::lock_guard lock(mu_);
  return lost_;
}

bool SimGpioBank::alive(int subscriber) const {
  std::lock_guard lock(mu_);
  return subscriber >= 0 && static_cast<size_t>(subscriber) < queues_.size() &&
         queues_[static_cast<size_t>(subscriber)].has_value();
}

int SimGpioBank::Subscribe() {
  std::lock_guard lock(mu_);
  if (lost_) return -1;
  queues_.emplace_back(std::deque<GpioEvent>());
  return static_cast<int>(queues_.size()) - 1;
}

void SimGpioBank::Unsubscribe(int subscriber) {
  std::lock_guard lock(mu_);
  if (subscriber >= 0 && static_cast<size_t>(subscriber) < queues_.size()) {
    queues_[static_cast<size_t>(subscriber)].reset();
  }
}

std::vector<GpioEvent> SimGpioBank::TakeEvents(int subscriber, std::int64_t timeout_ns) {
  std::unique_lock lock(mu_);
  if (subscriber < 0 || static_cast<size_t>(subscriber) >= queues_.size()) return {};
  // Looked up anew after the wait, not held by reference: another client's Subscribe can move
  // the queues, a loss of the lines frees this one.
  const auto i = static_cast<size_t>(subscriber);
  if (queues_[i] && queues_[i]->empty() && timeout_ns > 0) {
    cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                 [&] { return !queues_[i] || !queues_[i]->empty(); });
  }
  if (!queues_[i]) return {};
  std::vector<GpioEvent> out(queues_[i]->begin(), queues_[i]->end());
  queues_[i]->clear();
  return out;
}

namespace {
Status Gone() {
  return Unavailable("sim:gpio: the GPIO lines are gone (the simulator's `failure gpio lost`)");
}
}  // namespace

Status SimGpioLines::OnConfigure() {
  if (!bank_) return Unavailable("sim:gpio: no simulator GPIO bank attached");
  subscriber_ = bank_->Subscribe();
  return subscriber_ < 0 ? Gone() : Status::Ok();
}

Status SimGpioLines::OnDeactivate() {
  if (!bank_->alive(subscriber_)) return Gone();
  // Safe state: every output off.
  for (OutputLine l : {OutputLine::kStatusLed, OutputLine::kBeeper, OutputLine::kFiducialLights}) {
    bank_->SetOutput(l, false);
  }
  return Status::Ok();
}

Result<bool> SimGpioLines::ReadInput(InputLine line) {
  SOI_RETURN_IF_ERROR(RequireActive("ReadInput"));
  if (!bank_->alive(subscriber_)) return Gone();
  return bank_->input(line);
}

Status SimGpioLines::WriteOutput(OutputLine line, bool on) {
  SOI_RETURN_IF_ERROR(RequireActive("WriteOutput"));
  if (!bank_->alive(subscriber_)) return Gone();
  bank_->SetOutput(line, on);
  return Status::Ok();
}

Status SimGpioLines::WaitEvents(std::int64_t timeout_ns, std::vector<GpioEvent>* events) {
  SOI_RETURN_IF_ERROR(RequireActive("WaitEvents"));
  if (!bank_->alive(subscriber_)) return Gone();
  auto got = bank_->TakeEvents(subscriber_, timeout_ns);
  events->insert(events->end(), got.begin(), got.end());
  return Status::Ok();
}

void SimGamepadState::SetConnected(bool connected) {
  std::lock_guard lock(mu_);
  state_.connected = connected;
  state_.stamp_ns = clock_.NowNs();
}

void SimGamepadState::SetAxes(const std::array<double, 4>& axes) {
  std::lock_guard lock(mu_);
  for (size_t i = 0; i < axes.size(); ++i) state_.axes[i] = std::clamp(axes[i], -1.0, 1.0);
  state_.stamp_ns = clock_.NowNs();
}

void SimGamepadState::SetButtons(std::uint32_t buttons) {
  std::lock_guard lock(mu_);
  state_.buttons = buttons;
  state_.stamp_ns = clock_.NowNs();
}

void SimGamepadState::SetDeadman(bool held) {
  std::lock_guard lock(mu_);
  state_.deadman = held;
  state_.stamp_ns = clock_.NowNs();
}

hal::GamepadState SimGamepadState::Snapshot() const {
  std::lock_guard lock(mu_);
  hal::GamepadState s = state_;
  if (!s.connected) {
    // A disconnected pad reports neutral inputs: nothing it last said may keep the cart moving.
    s.axes = {};
    s.buttons = 0;
    s.deadman = false;
  }
  return s;
}

Status SimGamepad::Poll(hal::GamepadState* state) {
  SOI_RETURN_IF_ERROR(RequireActive("Poll"));
  *state = pad_->Snapshot();
  return Status::Ok();
}

}  // namespace soi::sim
