// Fault commands arrive from the control socket: any bytes must parse or fail cleanly, and a
// command that parses must print back to a command that parses to the same text.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "soi/hw_sim/fault_command.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  auto r = soi::sim::ParseFaultCommand(line);
  if (r.ok()) {
    const std::string text = r.value().ToString();
    auto back = soi::sim::ParseFaultCommand(text);
    if (!back.ok() || back.value().ToString() != text) std::abort();
  }
  return 0;
}
