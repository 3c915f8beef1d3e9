// The libusb backend's entry points in a build without libusb (SOI_WITH_LIBUSB=OFF).
#include "soi/cart/gamepad/usb_gamepad.hpp"

namespace soi::cart::gamepad {

bool UsbGamepadAvailable() {
  return false;
}

Result<std::unique_ptr<hal::Gamepad>> CreateUsbGamepad(const UsbGamepadOptions& options, Clock&) {
  SOI_RETURN_IF_ERROR(options.Validate());
  return Unsupported(
      "gamepad type 'usb': this build has no libusb backend (configure with "
      "SOI_WITH_LIBUSB=ON and libusb-1.0-0-dev installed)");
}

}  // namespace soi::cart::gamepad
