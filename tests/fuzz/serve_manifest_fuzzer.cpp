// libFuzzer harness: arbitrary bytes as what a web server hands a walker before its first range
// request (a publication's sea.json) and as an nginx access log in the soi_sea format. Neither
// parser may crash or throw; a manifest that parses must name a plain container file.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "soi/host/serve/nginx.hpp"
#include "soi/host/serve/publish.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto m = soi::serve::ParseManifest(text, "fuzz/sea.json");
  if (m.ok()) {
    const std::string c = (*m)["container"].get<std::string>();
    if (c.empty() || c.find('/') != std::string::npos) __builtin_trap();
  }
  const soi::serve::AccessLogSummary s = soi::serve::ParseAccessLog(text);
  if (s.ranged > s.requests) __builtin_trap();
  return 0;
}
