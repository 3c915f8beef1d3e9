// Fake devices for soi-cartd in-process tests, chosen by config through the backend registry
// (`type: fake`), as ros2_control picks a mock component: a drive that records what it is told,
// GPIO lines the test presses, a camera that streams blank gray frames at a fixed rate and
// states paraboloid intrinsics. Each is thread-safe: the daemon's threads call it while the test
// looks at it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "soi/cart/daemon/backends.hpp"
#include "soi/cart/daemon/config.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/hal/camera_source.hpp"
#include "soi/common/hal/gpio_lines.hpp"
#include "soi/common/hal/motor_drive.hpp"

namespace soi::cart::daemon::testing {

class FakeDrive final : public hal::MotorDrive {
 public:
  // What reached the drive, stamped with the daemon's clock (a quick stop or a speed write).
  struct Received {
    std::int64_t t_ns = 0;
    hal::WheelSpeeds command;
    bool quick_stop = false;
  };

  explicit FakeDrive(Clock& clock) : clock_(clock) {}
  std::string name() const override { return "fake:drive"; }
  Status Write(const hal::WheelSpeeds& command) override {
    std::lock_guard lock(mu_);
    if (!latched_.ok()) return FailedPrecondition("fake:drive: fault latched");
    last_ = command;
    ++writes_;
    if (command.left != 0 || command.right != 0) ++moving_writes_;
    received_.push_back({clock_.NowNs(), command, false});
    return Status::Ok();
  }
  Status Read(hal::DriveFeedback* f) override {
    std::lock_guard lock(mu_);
    f->stamp_ns = clock_.NowNs();
    f->speed = last_;
    f->enabled = active();
    f->bus_voltage = 48;
    return Status::Ok();
  }
  Status EmergencyStop() override {
    std::lock_guard lock(mu_);
    last_ = {};
    ++estops_;
    received_.push_back({clock_.NowNs(), {}, true});
    latched_ = FailedPrecondition("fake:drive: quick stop latched");
    return Status::Ok();
  }
  Status ClearFaults() override {
    std::lock_guard lock(mu_);
    latched_ = Status::Ok();
    return Status::Ok();
  }
  Status latched_fault() const override {
    std::lock_guard lock(mu_);
    return latched_;
  }

  hal::WheelSpeeds last() const {
    std::lock_guard lock(mu_);
    return last_;
  }
  int moving_writes() const {
    std::lock_guard lock(mu_);
    return moving_writes_;
  }
  int estops() const {
    std::lock_guard lock(mu_);
    return estops_;
  }
  std::vector<Received> received() const {
    std::lock_guard lock(mu_);
    return received_;
  }

 protected:
  Status OnConfigure() override { return Status::Ok(); }
  Status OnActivate() override { return Status::Ok(); }
  Status OnDeactivate() override {
    std::lock_guard lock(mu_);
    last_ = {};
    return Status::Ok();
  }
  Status OnCleanup() override { return Status::Ok(); }

 private:
  Clock& clock_;
  mutable std::mutex mu_;
  hal::WheelSpeeds last_;
  Status latched_;
  int writes_ = 0, moving_writes_ = 0, estops_ = 0;
  std::vector<Received> received_;
};

class FakeGpio final : public hal::GpioLines {
 public:
  explicit FakeGpio(Clock& clock) : clock_(clock) {}
  std::string name() const override { return "fake:gpio"; }
  // Presses (active) or releases an input line, as the hardware would report its edge.
  void Set(hal::InputLine line, bool active) {
    std::lock_guard lock(mu_);
    level_[static_cast<int>(line)] = active;
    pending_.push_back({line, active, clock_.NowNs()});
  }
  Result<bool> ReadInput(hal::InputLine line) override {
    std::lock_guard lock(mu_);
    return level_[static_cast<int>(line)];
  }
  Status WriteOutput(hal::OutputLine, bool) override { return Status::Ok(); }
  Status WaitEvents(std::int64_t, std::vector<hal::GpioEvent>* events) override {
    std::lock_guard lock(mu_);
    for (const hal::GpioEvent& e : pending_) events->push_back(e);
    pending_.clear();
    return Status::Ok();
  }

 protected:
  Status OnConfigure() override { return Status::Ok(); }
  Status OnActivate() override { return Status::Ok(); }
  Status OnDeactivate() override { return Status::Ok(); }
  Status OnCleanup() override { return Status::Ok(); }

 private:
  Clock& clock_;
  std::mutex mu_;
  bool level_[3] = {false, false, false};
  std::deque<hal::GpioEvent> pending_;
};

// Blank GRAY8 frames of `size` x `size` at `fps`, paced by the steady clock; states a paraboloid
// with the image circle filling the frame, or nothing when `state_intrinsics` is false.
class FakeCamera final : public hal::CameraSource {
 public:
  FakeCamera(Clock& clock, int size, bool state_intrinsics)
      : clock_(clock),
        size_(size),
        state_(state_intrinsics),
        pixels_(static_cast<std::size_t>(size) * static_cast<std::size_t>(size), 128) {}
  std::string name() const override { return "fake:camera"; }
  Result<hal::FrameFormat> Negotiate(const hal::FrameFormat& wanted) override {
    format_ = {size_, size_, hal::PixelFormat::kGray8, wanted.fps > 0 ? wanted.fps : 15.0};
    return format_;
  }
  Status SetExposure(const hal::Exposure&) override { return Status::Ok(); }
  Status Dequeue(std::int64_t timeout_ns, hal::CameraFrame* frame) override {
    const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / format_.fps));
    const auto now = std::chrono::steady_clock::now();
    if (next_ < now) next_ = now;
    if (next_ - now > std::chrono::nanoseconds(timeout_ns)) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns));
      return Status(StatusCode::kTimeout, "fake:camera: no frame yet");
    }
    std::this_thread::sleep_until(next_);
    next_ += period;
    frame->sequence = ++sequence_;
    frame->stamp_ns = clock_.NowNs();
    frame->format = format_;
    frame->data = pixels_;
    frame->buffer_id = 0;
    return Status::Ok();
  }
  Status Requeue(int) override { return Status::Ok(); }
  std::optional<camera::CameraSpec> StatedIntrinsics() const override {
    if (!state_) return std::nullopt;
    camera::CameraSpec s;
    s.model = "paraboloid";
    s.width = s.height = size_;
    const double c = (size_ - 1) / 2.0;
    s.parameters = {{"focal_radius", size_ / 4.0}, {"cx", c}, {"cy", c}};
    return s;
  }

 protected:
  Status OnConfigure() override { return Status::Ok(); }
  Status OnActivate() override {
    next_ = std::chrono::steady_clock::now();
    return Status::Ok();
  }
  Status OnDeactivate() override { return Status::Ok(); }
  Status OnCleanup() override { return Status::Ok(); }

 private:
  Clock& clock_;
  int size_;
  bool state_;
  std::vector<std::uint8_t> pixels_;
  hal::FrameFormat format_;
  std::uint64_t sequence_ = 0;
  std::chrono::steady_clock::time_point next_;
};

// The devices a test made, for it to look at (the daemon owns them).
struct FakeDevices {
  FakeDrive* drive = nullptr;
  FakeGpio* gpio = nullptr;
  FakeCamera* camera = nullptr;
};

// The built-in registry plus `fake` drive, gpio and camera backends whose devices are recorded
// in `out`. `camera_states_intrinsics`: whether the fake camera states a camera spec.
inline BackendRegistry WithFakes(FakeDevices* out, bool camera_states_intrinsics = true) {
  BackendRegistry r = BackendRegistry::Builtin();
  r.drives.Add(
      {"fake", nullptr, nullptr,
       [out](const CartdConfig&, Clock& clock) -> Result<std::unique_ptr<hal::MotorDrive>> {
         auto d = std::make_unique<FakeDrive>(clock);
         out->drive = d.get();
         return std::unique_ptr<hal::MotorDrive>(std::move(d));
       }});
  r.gpio.Add({"fake", nullptr, nullptr,
              [out](const CartdConfig&, Clock& clock) -> Result<std::unique_ptr<hal::GpioLines>> {
                auto g = std::make_unique<FakeGpio>(clock);
                out->gpio = g.get();
                return std::unique_ptr<hal::GpioLines>(std::move(g));
              }});
  r.cameras.Add({"fake", nullptr, nullptr,
                 [out, camera_states_intrinsics](const CartdConfig&, Clock& clock)
                     -> Result<std::unique_ptr<hal::CameraSource>> {
                   auto c = std::make_unique<FakeCamera>(clock, 256, camera_states_intrinsics);
                   out->camera = c.get();
                   return std::unique_ptr<hal::CameraSource>(std::move(c));
                 }});
  return r;
}

}  // namespace soi::cart::daemon::testing
