// Fuzzes PNG decoding from memory: any input must yield an image or a Status (libpng's longjmp
// contained), never a crash, leak or unbounded allocation.
#include <cstddef>
#include <cstdint>
#include <span>

#include "soi/common/image/png.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace soi::image;
  PngReadOptions options;
  options.max_pixels = 4 << 20;
  auto image = DecodePng(std::span<const std::uint8_t>(data, size), options, "fuzz input");
  if (image.ok()) {
    // Whatever decodes must re-encode and read back to the same pixels.
    auto bytes = EncodePng(*image, {.compression_level = 1});
    if (!bytes.ok()) __builtin_trap();
    auto back = DecodePng(*bytes);
    if (!back.ok() || !SameContent(*back, *image)) __builtin_trap();
  }
  return 0;
}
