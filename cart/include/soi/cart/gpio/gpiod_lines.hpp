// The libgpiod 1.6 backend of hal::GpioLines (config `gpio: {type: gpiod, ...}`):
//
//   gpio:
//     type: gpiod
//     chip: gpiochip0          # a name (gpiochip0), a path (/dev/gpiochip0) or a label
//     consumer: soi-cartd      # shown by gpioinfo as the lines' user
//     debounce_ms: 10
//     estop:        {line: 17, active_low: true, bias: pull-up}   # required
//     bumper_front: {line: BUMPER_F, active_low: true}            # offset or line name
//     bumper_rear:  {line: 23}
//     status_led:   {line: 5}
//     beeper:       {line: 6, default: false}                     # the safe (inactive) value
//     fiducial_lights: {line: 13, active_low: true}
//
// Inputs are requested for both-edge events and debounced in software (Debouncer); outputs are
// requested as outputs holding their safe default, and go back to it on Deactivate. Levels are
// logical: libgpiod applies `active_low`. Lines left out of the config are absent: using one is
// kFailedPrecondition naming it. The e-stop's level at Activate is queued as the first event.
//
// Event stamps are on the injected clock: the kernel stamps an edge on CLOCK_MONOTONIC, and the
// backend carries the edge's age (CLOCK_MONOTONIC now minus the stamp) over to clock.NowNs().
// Debounce deadlines and WaitEvents' timeout are on the injected clock too (WaitEvents also
// returns after `timeout_ns` of real time, so a clock that does not move cannot hang it).
//
// Thread-safety: bound to one thread (the control loop), like every Device.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/hal/gpio_lines.hpp"

namespace soi::cart::gpio {

enum class Bias { kAsIs, kDisabled, kPullUp, kPullDown };

struct LineOptions {
  bool configured = false;  // false: the line is not wired on this cart
  int offset = -1;          // the line's offset on the chip, or -1 when found by `name`
  std::string name;         // the line's name (gpioinfo), when `offset` is -1
  bool active_low = false;
  Bias bias = Bias::kAsIs;     // inputs only
  bool default_value = false;  // outputs only: the logical level at request and Deactivate
  // "17" or "'ESTOP'", for messages.
  std::string Describe() const;
};

struct GpiodOptions {
  std::string chip = "gpiochip0";
  std::string consumer = "soi-cartd";
  int debounce_ms = 10;
  std::array<LineOptions, 3> inputs{};   // by hal::InputLine
  std::array<LineOptions, 3> outputs{};  // by hal::OutputLine
  // Checks what the YAML types cannot: the e-stop is configured, no line is used twice.
  Status Validate() const;
};

// Reads the `gpio` section; errors are recorded on its Document (unknown keys with "did you
// mean"). The caller checks the Document's status, then Validate().
GpiodOptions ParseGpiodOptions(const config::Node& node);

// Whether this build has the libgpiod backend (SOI_WITH_GPIOD).
bool GpiodAvailable();

// The backend, unconfigured. Without libgpiod in the build: kUnsupported saying so.
// Invalid options: kInvalidArgument from Validate().
Result<std::unique_ptr<hal::GpioLines>> CreateGpiodLines(const GpiodOptions& options, Clock& clock);

}  // namespace soi::cart::gpio
