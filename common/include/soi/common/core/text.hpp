// Small text helpers every module's messages use. Thread-safe: free functions.
#pragma once

#include <cstdint>
#include <string>

namespace soi {

// "0x" and the value's upper-case hex digits, zero-padded to at least `digits` (register
// addresses, fault bits, CRCs in error messages): Hex(0x200e, 4) == "0x200E".
std::string Hex(std::uint64_t value, int digits = 1);

}  // namespace soi
