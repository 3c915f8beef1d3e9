// GpioLines: the cart's discrete inputs (e-stop, bumpers) and outputs (status LED, beeper,
// fiducial-light relay). Backends: libgpiod 1.6 (chip + offsets or names from the config,
// active-low, debounced edge events) and the simulator's.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "soi/common/hal/device.hpp"

namespace soi::hal {

enum class InputLine { kEstop, kBumperFront, kBumperRear };
enum class OutputLine { kStatusLed, kBeeper, kFiducialLights };
std::string_view InputLineName(InputLine l);
std::string_view OutputLineName(OutputLine l);

// A debounced change of an input. `active` is the logical level (e-stop pressed, bumper hit)
// after the backend applied the line's polarity.
struct GpioEvent {
  InputLine line = InputLine::kEstop;
  bool active = false;
  std::int64_t stamp_ns = 0;
};

class GpioLines : public Device {
 public:
  virtual Result<bool> ReadInput(InputLine line) = 0;
  virtual Status WriteOutput(OutputLine line, bool on) = 0;
  // Waits up to `timeout_ns` for input changes and appends them to `events` (possibly none:
  // a timeout is not an error).
  virtual Status WaitEvents(std::int64_t timeout_ns, std::vector<GpioEvent>* events) = 0;
};

}  // namespace soi::hal
