// Fuzzes soi-cartd's config parser: any text gives a config or a located error, never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "soi/cart/daemon/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto c = soi::cart::daemon::ParseCartdConfig(text, "fuzz.yaml", "/nonexistent");
  if (!c.ok() && c.status().message().empty()) __builtin_trap();
  return 0;
}
