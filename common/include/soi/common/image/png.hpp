// PNG read and write through libpng, to and from files and memory.
//
// Reading normalises every PNG to 8 bits per channel:
//   - gray (any bit depth)             -> kGray8 (1, 2, 4-bit samples scaled to 0..255)
//   - gray + alpha                     -> kGray8 (alpha discarded, not composited)
//   - RGB, palette                     -> kRgb8
//   - RGBA                             -> kRgb8 (alpha discarded, not composited)
//   - 16-bit samples                   -> 8 bits, rounded: v8 = round(v16 * 255 / 65535)
//   - tRNS transparency                -> ignored; interlaced files are de-interlaced.
// Writing takes kGray8 or kRgb8 and stores it losslessly (8-bit gray or RGB, no interlace), so a
// write then a read gives back the same pixels bit for bit.
//
// Every failure is a Status whose message names the file (or "<memory>") and what libpng found.
// libpng reports errors by longjmp; that is contained inside png.cpp (no C++ object with a
// destructor lives in a frame that is longjmp'd over). The functions are thread-safe: each call
// uses its own libpng structures.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::image {

struct PngReadOptions {
  // Upper bound on width * height, checked from the header before allocating.
  std::int64_t max_pixels = std::int64_t{1} << 26;
};

struct PngWriteOptions {
  int compression_level = 6;  // zlib 0 (store) .. 9 (smallest)
  Status Validate() const;
};

// `name` is what error messages call the input.
Result<Image> DecodePng(std::span<const std::uint8_t> png, const PngReadOptions& options = {},
                        std::string_view name = "<memory>");
Result<Image> ReadPng(const std::filesystem::path& path, const PngReadOptions& options = {});

Result<std::vector<std::uint8_t>> EncodePng(ConstImageView image,
                                            const PngWriteOptions& options = {});
// Writes the whole file (replacing an existing one); errors carry the path and errno text.
Status WritePng(const std::filesystem::path& path, ConstImageView image,
                const PngWriteOptions& options = {});

}  // namespace soi::image
