// Fuzzes JPEG header probing and decoding (strict and lenient, native and converted output)
// with one reused decoder, as a frame loop would use it. Any input must yield an image or a
// Status, never a crash, leak or unbounded allocation.
#include <cstddef>
#include <cstdint>
#include <span>

#include "soi/common/image/jpeg.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace soi::image;
  static auto decoder = JpegDecoder::Create();
  if (!decoder.ok()) return 0;
  const std::span<const std::uint8_t> bytes(data, size);
  auto header = decoder->ReadHeader(bytes);
  JpegDecodeOptions options;
  options.max_pixels = 4 << 20;  // stays well inside the fuzzer's memory limit
  options.strict = size % 2 == 0;
  options.output =
      size % 3 == 0 ? JpegDecodeOptions::Output::kGray8 : JpegDecodeOptions::Output::kNative;
  static Image out;  // reused, like a capture loop's frame
  const soi::Status s = decoder->Decode(bytes, &out, options);
  if (s.ok() && header.ok()) {
    // A successful decode must agree with the header.
    if (out.width() != header->width || out.height() != header->height) __builtin_trap();
  }
  return 0;
}
