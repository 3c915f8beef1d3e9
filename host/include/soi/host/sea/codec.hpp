// Image codecs of the sea-of-images container: reference images (I-frames) as they are, residual
// images (P-frames) as target - prediction + 128, clamped to 8 bits, through the same codec.
// JPEG goes through TurboJPEG (common/image); JPEG XL through libjxl 0.7. docs/compression.md
// says which one `soi compress` uses and why.
//
// Free functions; each call makes its own codec handles, so concurrent calls are safe.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::sea {

enum class Codec : std::uint8_t { kJpeg = 0, kJxl = 1 };
const char* CodecName(Codec codec);
// "jpeg" or "jxl"; InvalidArgument otherwise.
Result<Codec> ParseCodec(const std::string& name);

struct CodecOptions {
  Codec codec = Codec::kJpeg;
  int quality = 85;    // 1..100 (JPEG quality; for JPEG XL mapped to a distance as cjxl does)
  int jxl_effort = 3;  // libjxl effort 1..9
  // Empty when valid, else what is wrong.
  Status Validate() const;
};

// RGB8 in, bytes out.
Result<std::vector<std::uint8_t>> EncodeImage(const image::Image& rgb, const CodecOptions& options);
// Decodes an RGB8 image of exactly width x height (Corrupt otherwise; the caller knows the size).
Result<image::Image> DecodeImage(std::span<const std::uint8_t> bytes, Codec codec, int width,
                                 int height);

// The residual image target - prediction + 128 (clamped), both RGB8 of one size.
Result<image::Image> ResidualOf(const image::Image& target, const image::Image& prediction);
// prediction + residual - 128 (clamped): the decoded image.
Result<image::Image> AddResidual(const image::Image& prediction, const image::Image& residual);

// Sum of squared residuals per pixel of target against prediction, on every `step`-th pixel
// both ways (the residual energy the collapse priority and the offset search minimise).
double ResidualEnergy(const image::Image& target, const image::Image& prediction, int step = 1);

}  // namespace soi::sea
