// The libusb-1.0 backend of hal::Gamepad (config `gamepad: {type: usb, ...}`) for Xbox 360
// class wired pads:
//
//   gamepad:
//     type: usb
//     device: "045e:028e"     # vendor:product, hex
//     interface: 0
//     dead_zone: 0.15         # radial, fraction of full deflection
//     deadman: [right_shoulder, right_trigger]   # any held = deadman (button names or triggers)
//     trigger_threshold: 0.5  # a trigger counts past this fraction of its travel
//     reopen_ms: 1000         # re-open period when the bus has no hot-plug events
//     required: false         # true: Configure fails when the pad is not plugged in
//
// Configure initialises libusb, registers a hot-plug callback for the pad (where libusb has
// hot-plug support; otherwise Poll re-opens every reopen_ms) and opens the pad if it is there:
// kernel driver auto-detach, interface claimed, the interrupt IN endpoint found. Activate
// submits asynchronous interrupt IN transfers. Poll runs libusb's event handling without
// blocking (libusb_handle_events_timeout_completed, zero timeout), so the transfer and hot-plug
// callbacks run on the thread that calls Poll (the control loop), never on a thread of their
// own. A pad that goes away reports connected = false (not an error) and is re-opened when it
// comes back. Stamps are the injected clock's time when Poll took the report in.
//
// Thread-safety: bound to one thread (the one calling Poll), like every Device.
#pragma once

#include <cstdint>
#include <memory>

#include "soi/cart/gamepad/xbox360_report.hpp"
#include "soi/common/config/yaml.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/hal/gamepad.hpp"

namespace soi::cart::gamepad {

struct UsbGamepadOptions {
  std::uint16_t vendor_id = 0x045e;   // Microsoft
  std::uint16_t product_id = 0x028e;  // Xbox 360 wired controller
  int interface_number = 0;
  int reopen_ms = 1000;
  bool required = false;
  GamepadMapping mapping;
  Status Validate() const;
};

// Reads the `gamepad` section; errors are recorded on its Document.
UsbGamepadOptions ParseUsbGamepadOptions(const config::Node& node);
// The mapping fields (dead_zone, deadman, trigger_threshold) of a gamepad section; shared with
// other gamepad backends. `node` must be a map already checked with ExpectMap.
GamepadMapping ParseGamepadMapping(const config::Node& node);

// Whether this build has the libusb backend (SOI_WITH_LIBUSB).
bool UsbGamepadAvailable();

// The backend, unconfigured. Without libusb in the build: kUnsupported saying so.
Result<std::unique_ptr<hal::Gamepad>> CreateUsbGamepad(const UsbGamepadOptions& options,
                                                       Clock& clock);

}  // namespace soi::cart::gamepad
