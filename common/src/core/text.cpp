#include "soi/common/core/text.hpp"

#include <algorithm>
#include <cstdio>

namespace soi {

std::string Hex(std::uint64_t value, int digits) {
  char buf[24];
  const int n = std::snprintf(buf, sizeof buf, "0x%0*llX", std::clamp(digits, 1, 16),
                              static_cast<unsigned long long>(value));
  return n > 0 ? std::string(buf) : std::string();
}

}  // namespace soi
