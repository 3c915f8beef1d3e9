#include "soi/common/dataset/crc32c.hpp"

#include <boost/crc.hpp>
#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

namespace soi::dataset {
namespace {

constexpr uint32_t kPoly = 0x1EDC6F41;

uint32_t Reflect32(uint32_t v) {
  uint32_t r = 0;
  for (int i = 0; i < 32; ++i)
    if ((v & (1u << i)) != 0) r |= 1u << (31 - i);
  return r;
}

}  // namespace

uint32_t internal::Crc32cExtendPortable(uint32_t crc, const void* data, size_t size) {
  // Boost keeps the running remainder before the final xor, and takes the initial one in the
  // unreflected bit order even for a reflected CRC: seed it with the previous CRC undone and
  // reflected (unreflected, every split but the first gave a wrong CRC wherever SSE 4.2 is
  // missing, arm64 carts included).
  boost::crc_optimal<32, kPoly, 0xFFFFFFFF, 0xFFFFFFFF, true, true> c(Reflect32(crc ^ 0xFFFFFFFFu));
  c.process_bytes(data, size);
  return c.checksum();
}

namespace {

#if defined(__x86_64__)
__attribute__((target("sse4.2"))) uint32_t ExtendHardware(uint32_t crc, const uint8_t* p,
                                                          size_t n) {
  uint64_t state = crc ^ 0xFFFFFFFFu;
  while (n >= 8) {
    uint64_t word = 0;
    std::memcpy(&word, p, 8);  // unaligned-safe load
    state = _mm_crc32_u64(state, word);
    p += 8;
    n -= 8;
  }
  auto state32 = static_cast<uint32_t>(state);
  while (n > 0) {
    state32 = _mm_crc32_u8(state32, *p);
    ++p;
    --n;
  }
  return state32 ^ 0xFFFFFFFFu;
}

const bool kHaveHardware = __builtin_cpu_supports("sse4.2");
#else
const bool kHaveHardware = false;
#endif

}  // namespace

uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
#if defined(__x86_64__)
  if (kHaveHardware) return ExtendHardware(crc, p, size);
#endif
  return internal::Crc32cExtendPortable(crc, p, size);
}

uint32_t Crc32c(const void* data, size_t size) {
  return Crc32cExtend(0, data, size);
}

bool Crc32cIsHardware() {
  return kHaveHardware;
}

int64_t LocateSingleByteError(std::span<const uint8_t> covered, uint32_t stored) {
  const uint32_t syndrome = Crc32c(covered) ^ stored;
  if (syndrome == 0) return -1;
  // Damage confined to one byte of the stored CRC leaves a syndrome with one non-zero byte.
  for (int i = 0; i < 4; ++i) {
    if ((syndrome & ~(0xFFu << (8 * i))) == 0) return static_cast<int64_t>(covered.size()) + i;
  }
  // CRC is affine: for equal lengths crc(a) ^ crc(b) is the zero-initialised CRC of a ^ b. An
  // error byte v at offset p is the raw CRC of v followed by (size - 1 - p) zero bytes.
  const size_t n = covered.size();
  for (unsigned v = 1; v < 256; ++v) {
    boost::crc_optimal<32, kPoly, 0, 0, true, true> raw;
    raw.process_byte(static_cast<unsigned char>(v));
    for (size_t k = 0; k < n; ++k) {
      if (raw.checksum() == syndrome) return static_cast<int64_t>(n - 1 - k);
      raw.process_byte(0);
    }
  }
  return -1;
}

}  // namespace soi::dataset
