// The sampling and blending of one output row: each pixel's bilinear taps in the (up to three)
// source textures at the coordinates the warp gave it, blended with the barycentric weights.
// Two implementations with bit-identical results: portable integer code, and AVX2 (8 pixels at
// once, gathered taps, 16-bit lanes) chosen at run time where the processor has it. Plain
// functions over caller-owned memory: rows run on separate threads without locks.
#pragma once

#include <cstddef>
#include <cstdint>

#include "warp_kernel.hpp"

namespace soi::render::detail {

struct BlendRow {
  int sources = 0;  // 1..3
  const Texture* textures[3] = {nullptr, nullptr, nullptr};
  // Source coordinates of the row's pixels (NaN: the source does not see the pixel).
  const float* map_x[3] = {nullptr, nullptr, nullptr};
  const float* map_y[3] = {nullptr, nullptr, nullptr};
  // Optional: the row's blocks of 8 whose coordinates are a start and a slope instead
  // (LinearBlocks, this row's part: linear[b], params + 12 * b); their maps are not read.
  const std::uint8_t* linear = nullptr;
  const float* params = nullptr;
  // The weights in 1/256, summing to 256 (every source covers the pixel), and as floats (the
  // renormalised blend where some source does not).
  std::uint32_t wfix[3] = {0, 0, 0};
  float weights[3] = {0, 0, 0};
};

// Writes `n` pixels to `rgb` (RGB8; black where no source covers the pixel) and, when non-null,
// `mask` (255 covered, 0 not). Returns the covered pixels.
std::size_t SampleBlendRowPortable(const BlendRow& row, int n, std::uint8_t* rgb,
                                   std::uint8_t* mask);
// The same, 8 pixels at a time; only where HaveAvx2().
std::size_t SampleBlendRowAvx2(const BlendRow& row, int n, std::uint8_t* rgb, std::uint8_t* mask);
bool HaveAvx2();
// The fastest this processor runs.
std::size_t SampleBlendRow(const BlendRow& row, int n, std::uint8_t* rgb, std::uint8_t* mask);

}  // namespace soi::render::detail
