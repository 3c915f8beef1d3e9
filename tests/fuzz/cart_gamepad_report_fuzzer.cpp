// libFuzzer harness for the Xbox 360 input report parser (bytes from a USB device are outside
// input). Whatever the bytes, parsing either fails with a message or gives a state whose sticks
// are in [-1, 1].
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "soi/cart/gamepad/xbox360_report.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace soi::cart::gamepad;
  const auto r = ParseXbox360Report(std::span<const std::uint8_t>(data, size));
  if (!r.ok()) {
    if (r.status().message().empty()) std::abort();
    return 0;
  }
  if (size != kXbox360ReportBytes) std::abort();
  GamepadMapping m;
  // Vary the dead zone with the unused tail bytes so the fuzzer explores the mapping too.
  m.dead_zone = data[14] / 256.0;
  const soi::hal::GamepadState s = ToGamepadState(*r, m, 0);
  for (double a : s.axes)
    if (!std::isfinite(a) || a < -1.0 || a > 1.0) std::abort();
  return 0;
}
