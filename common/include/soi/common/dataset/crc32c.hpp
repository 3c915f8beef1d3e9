// CRC32C (Castagnoli, reflected, init and final xor 0xFFFFFFFF): the checksum of every index
// record and every frame of a dataset. Uses the SSE4.2 crc32 instruction when the CPU has it and
// Boost.CRC otherwise; both give Crc32c("123456789") == 0xE3069283. Pure functions, thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace soi::dataset {

// CRC32C of `size` bytes at `data`.
uint32_t Crc32c(const void* data, size_t size);
// Continues a CRC32C: Crc32cExtend(Crc32c(a), b) == Crc32c(a followed by b).
uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t size);
inline uint32_t Crc32c(std::span<const uint8_t> bytes) {
  return Crc32c(bytes.data(), bytes.size());
}

// Whether the hardware path is in use (for benchmarks and reports).
bool Crc32cIsHardware();

namespace internal {
// The table-driven path (no SSE 4.2), exposed so tests check it on machines that have the
// instruction.
uint32_t Crc32cExtendPortable(uint32_t crc, const void* data, size_t size);
}  // namespace internal

// For a block whose stored CRC32C does not match, finds the single byte that, if it were the only
// damaged byte, explains the mismatch. `covered` are the bytes the CRC covers and `stored` the CRC
// as read. Returns the offset within `covered` (0..size-1), or size + i when the damage is byte i
// of the stored CRC itself, or -1 when no single damaged byte explains it. Cost grows as
// 255 * size, so callers bound `size`.
int64_t LocateSingleByteError(std::span<const uint8_t> covered, uint32_t stored);

}  // namespace soi::dataset
