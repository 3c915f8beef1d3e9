// The libgpiod backend's entry points in a build without libgpiod (SOI_WITH_GPIOD=OFF).
#include "soi/cart/gpio/gpiod_lines.hpp"

namespace soi::cart::gpio {

bool GpiodAvailable() {
  return false;
}

Result<std::unique_ptr<hal::GpioLines>> CreateGpiodLines(const GpiodOptions& options, Clock&) {
  SOI_RETURN_IF_ERROR(options.Validate());
  return Unsupported(
      "gpio type 'gpiod': this build has no libgpiod backend (configure with "
      "SOI_WITH_GPIOD=ON and libgpiod-dev 1.6 installed)");
}

}  // namespace soi::cart::gpio
