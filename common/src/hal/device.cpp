#include "soi/common/hal/device.hpp"

#include "soi/common/hal/camera_source.hpp"
#include "soi/common/hal/gpio_lines.hpp"

namespace soi::hal {

std::string_view DeviceStateName(DeviceState s) {
  switch (s) {
    case DeviceState::kUnconfigured: return "unconfigured";
    case DeviceState::kInactive: return "inactive";
    case DeviceState::kActive: return "active";
    case DeviceState::kError: return "error";
  }
  return "?";
}

std::string_view InputLineName(InputLine l) {
  switch (l) {
    case InputLine::kEstop: return "estop";
    case InputLine::kBumperFront: return "bumper_front";
    case InputLine::kBumperRear: return "bumper_rear";
  }
  return "?";
}

std::string_view OutputLineName(OutputLine l) {
  switch (l) {
    case OutputLine::kStatusLed: return "status_led";
    case OutputLine::kBeeper: return "beeper";
    case OutputLine::kFiducialLights: return "fiducial_lights";
  }
  return "?";
}

std::string_view PixelFormatName(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMjpeg: return "MJPEG";
    case PixelFormat::kYuyv: return "YUYV";
    case PixelFormat::kRgb24: return "RGB24";
    case PixelFormat::kGray8: return "GRAY8";
  }
  return "?";
}

Status Device::Transition(DeviceState from, DeviceState to, Status (Device::*hook)(),
                          const char* what) {
  if (state_ != from) {
    return FailedPrecondition(name() + ": " + what + " needs state " +
                              std::string(DeviceStateName(from)) + ", device is " +
                              std::string(DeviceStateName(state_)));
  }
  Status s = (this->*hook)();
  if (!s.ok()) {
    state_ = DeviceState::kError;
    return s.WithContext(name() + ": " + what);
  }
  state_ = to;
  return s;
}

Status Device::Configure() {
  return Transition(DeviceState::kUnconfigured, DeviceState::kInactive, &Device::OnConfigure,
                    "configure");
}

Status Device::Activate() {
  return Transition(DeviceState::kInactive, DeviceState::kActive, &Device::OnActivate, "activate");
}

Status Device::Deactivate() {
  return Transition(DeviceState::kActive, DeviceState::kInactive, &Device::OnDeactivate,
                    "deactivate");
}

Status Device::Cleanup() {
  // From any state but unconfigured: after an error this is the way back.
  if (state_ == DeviceState::kUnconfigured) return Status::Ok();
  if (state_ == DeviceState::kActive) {
    // Leave the safe state behind us even when asked to clean up an active device.
    Status d = OnDeactivate();
    if (!d.ok()) {
      state_ = DeviceState::kError;
      return d.WithContext(name() + ": deactivate before cleanup");
    }
  }
  Status s = OnCleanup();
  state_ = s.ok() ? DeviceState::kUnconfigured : DeviceState::kError;
  return s.ok() ? s : s.WithContext(name() + ": cleanup");
}

Status Device::RequireActive(std::string_view call) const {
  if (state_ == DeviceState::kActive) return Status::Ok();
  return FailedPrecondition(name() + ": " + std::string(call) + " while " +
                            std::string(DeviceStateName(state_)));
}

}  // namespace soi::hal
