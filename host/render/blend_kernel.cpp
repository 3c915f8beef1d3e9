#include "blend_kernel.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cstring>

namespace soi::render::detail {

namespace {

constexpr std::uint32_t kLo = 0x00ff00ffu;

// One pixel, the reference both implementations share: returns the packed RGB (0 when no
// source covers it) and whether any did.
inline bool BlendPixel(const BlendRow& row, int x, std::uint32_t* rgb) {
  std::uint32_t texel[3] = {0, 0, 0};
  int hit_mask = 0;
  for (int k = 0; k < row.sources; ++k) {
    if (SampleTexture(*row.textures[k], row.map_x[k][x], row.map_y[k][x], &texel[k])) {
      hit_mask |= 1 << k;
    }
  }
  if (hit_mask == 0) {
    *rgb = 0;
    return false;
  }
  if (hit_mask == (1 << row.sources) - 1) {
    // Two channels per word: 255 * 256 + 128 fits each 16-bit lane.
    std::uint32_t rb = 0x00800080u, ga = 0x00800080u;
    for (int k = 0; k < row.sources; ++k) {
      rb += (texel[k] & kLo) * row.wfix[k];
      ga += ((texel[k] >> 8) & kLo) * row.wfix[k];
    }
    *rgb = ((rb >> 8) & kLo) | (((ga >> 8) & kLo) << 8);
    return true;
  }
  // Some source does not see the pixel: the others' weights, renormalised.
  float acc[3] = {0, 0, 0};
  float wsum = 0;
  for (int k = 0; k < row.sources; ++k) {
    if (!(hit_mask & (1 << k))) continue;
    for (int ch = 0; ch < 3; ++ch) {
      acc[ch] += row.weights[k] * static_cast<float>((texel[k] >> (8 * ch)) & 0xffu);
    }
    wsum += row.weights[k];
  }
  const float inv = 1.0f / wsum;
  std::uint32_t c = 0;
  for (int ch = 0; ch < 3; ++ch) {
    c |= static_cast<std::uint32_t>(std::min(acc[ch] * inv + 0.5f, 255.0f)) << (8 * ch);
  }
  *rgb = c;
  return true;
}

inline std::size_t BlendPixels(const BlendRow& row, int x0, int x1, std::uint8_t* rgb,
                               std::uint8_t* mask) {
  std::size_t covered = 0;
  for (int x = x0; x < x1; ++x) {
    std::uint32_t c = 0;
    const bool hit = BlendPixel(row, x, &c);
    rgb[3 * x] = static_cast<std::uint8_t>(c);
    rgb[3 * x + 1] = static_cast<std::uint8_t>(c >> 8);
    rgb[3 * x + 2] = static_cast<std::uint8_t>(c >> 16);
    if (mask != nullptr) mask[x] = hit ? 255 : 0;
    covered += hit ? 1 : 0;
  }
  return covered;
}

// ---------------------------------------------------------------- AVX2

#define SOI_AVX2 __attribute__((target("avx2,fma")))

// (a * (128 - w) + b * w + 64) >> 7 per 16-bit lane: the portable lerp's arithmetic exactly.
SOI_AVX2 inline __m256i Lerp16(__m256i a, __m256i b, __m256i w) {
  const __m256i inv = _mm256_sub_epi16(_mm256_set1_epi16(128), w);
  const __m256i s = _mm256_add_epi16(_mm256_mullo_epi16(a, inv), _mm256_mullo_epi16(b, w));
  return _mm256_srli_epi16(_mm256_add_epi16(s, _mm256_set1_epi16(64)), 7);
}

// Eight bilinear samples of one texture at 1/128-pixel coordinates (X, Y, lanes of invalid
// pixels zeroed beforehand), as 16-bit channels: lo holds pixels 0, 1, 4, 5 and hi 2, 3, 6, 7
// (the order of unpacklo/unpackhi, undone by the final pack).
SOI_AVX2 inline void Bilinear8(const Texture& t, __m256i X, __m256i Y, __m256i* lo, __m256i* hi) {
  const __m256i m127 = _mm256_set1_epi32(127);
  const __m256i stride = _mm256_set1_epi32(static_cast<int>(t.stride));
  const __m256i idx = _mm256_add_epi32(_mm256_mullo_epi32(_mm256_srli_epi32(Y, 7), stride),
                                       _mm256_srli_epi32(X, 7));
  const int* base = reinterpret_cast<const int*>(t.texels.data());
  const int* below = base + t.stride;
  const __m256i p00 = _mm256_i32gather_epi32(base, idx, 4);
  const __m256i p01 = _mm256_i32gather_epi32(base + 1, idx, 4);
  const __m256i p10 = _mm256_i32gather_epi32(below, idx, 4);
  const __m256i p11 = _mm256_i32gather_epi32(below + 1, idx, 4);
  // Each pixel's weight in both 16-bit halves of its word, then in all four channels.
  const __m256i ax = _mm256_and_si256(X, m127), ay = _mm256_and_si256(Y, m127);
  const __m256i ax2 = _mm256_or_si256(ax, _mm256_slli_epi32(ax, 16));
  const __m256i ay2 = _mm256_or_si256(ay, _mm256_slli_epi32(ay, 16));
  const __m256i axl = _mm256_unpacklo_epi32(ax2, ax2), axh = _mm256_unpackhi_epi32(ax2, ax2);
  const __m256i ayl = _mm256_unpacklo_epi32(ay2, ay2), ayh = _mm256_unpackhi_epi32(ay2, ay2);
  const __m256i z = _mm256_setzero_si256();
  const __m256i top_l = Lerp16(_mm256_unpacklo_epi8(p00, z), _mm256_unpacklo_epi8(p01, z), axl);
  const __m256i top_h = Lerp16(_mm256_unpackhi_epi8(p00, z), _mm256_unpackhi_epi8(p01, z), axh);
  const __m256i bot_l = Lerp16(_mm256_unpacklo_epi8(p10, z), _mm256_unpacklo_epi8(p11, z), axl);
  const __m256i bot_h = Lerp16(_mm256_unpackhi_epi8(p10, z), _mm256_unpackhi_epi8(p11, z), axh);
  *lo = Lerp16(top_l, bot_l, ayl);
  *hi = Lerp16(top_h, bot_h, ayh);
}

}  // namespace

std::size_t SampleBlendRowPortable(const BlendRow& row, int n, std::uint8_t* rgb,
                                   std::uint8_t* mask) {
  return BlendPixels(row, 0, n, rgb, mask);
}

SOI_AVX2 std::size_t SampleBlendRowAvx2(const BlendRow& row, int n, std::uint8_t* rgb,
                                        std::uint8_t* mask) {
  const int ns = row.sources;
  std::size_t covered = 0;
  const __m256 lo_bound = _mm256_set1_ps(-0.5f), one = _mm256_set1_ps(1.0f),
               scale = _mm256_set1_ps(128.0f);
  __m256 x_max[3], y_max[3];
  __m256i wfix[3];
  for (int k = 0; k < ns; ++k) {
    x_max[k] = _mm256_set1_ps(static_cast<float>(row.textures[k]->width) - 0.5f);
    y_max[k] = _mm256_set1_ps(static_cast<float>(row.textures[k]->height) - 0.5f);
    wfix[k] = _mm256_set1_epi16(static_cast<short>(row.wfix[k]));
  }
  // RGBA words to packed RGB, 4 pixels per 128-bit lane into its first 12 bytes.
  const __m256i to_rgb = _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1, 0,
                                          1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    __m256i X[3], Y[3];
    int all = 0xff, any = 0;
    for (int k = 0; k < ns; ++k) {
      const __m256 fx = _mm256_loadu_ps(row.map_x[k] + x);
      const __m256 fy = _mm256_loadu_ps(row.map_y[k] + x);
      // Ordered comparisons: NaN is outside.
      const __m256 in = _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(fx, lo_bound, _CMP_GE_OQ),
                                                    _mm256_cmp_ps(fy, lo_bound, _CMP_GE_OQ)),
                                      _mm256_and_ps(_mm256_cmp_ps(fx, x_max[k], _CMP_LE_OQ),
                                                    _mm256_cmp_ps(fy, y_max[k], _CMP_LE_OQ)));
      const int bits = _mm256_movemask_ps(in);
      all &= bits;
      any |= bits;
      const __m256i valid = _mm256_castps_si256(in);
      // +1: the border column/row; positive, so truncation is the floor.
      X[k] = _mm256_and_si256(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_add_ps(fx, one), scale)),
                              valid);
      Y[k] = _mm256_and_si256(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_add_ps(fy, one), scale)),
                              valid);
    }
    if (any == 0) {
      std::memset(rgb + 3 * x, 0, 24);
      if (mask != nullptr) std::memset(mask + x, 0, 8);
      continue;
    }
    if (all != 0xff) {
      // A coverage edge: renormalised weights per pixel.
      covered += BlendPixels(row, x, x + 8, rgb, mask);
      continue;
    }
    const __m256i half = _mm256_set1_epi16(128);
    __m256i acc_l = half, acc_h = half;
    for (int k = 0; k < ns; ++k) {
      __m256i lo, hi;
      Bilinear8(*row.textures[k], X[k], Y[k], &lo, &hi);
      acc_l = _mm256_add_epi16(acc_l, _mm256_mullo_epi16(lo, wfix[k]));
      acc_h = _mm256_add_epi16(acc_h, _mm256_mullo_epi16(hi, wfix[k]));
    }
    const __m256i rgba =
        _mm256_packus_epi16(_mm256_srli_epi16(acc_l, 8), _mm256_srli_epi16(acc_h, 8));
    const __m256i packed = _mm256_shuffle_epi8(rgba, to_rgb);
    std::uint8_t* o = rgb + 3 * x;
    // The first lane's 16-byte store spills 4 bytes that the second lane's then overwrites.
    _mm_storeu_si128(reinterpret_cast<__m128i*>(o), _mm256_castsi256_si128(packed));
    const __m128i second = _mm256_extracti128_si256(packed, 1);
    _mm_storel_epi64(reinterpret_cast<__m128i*>(o + 12), second);
    const std::uint32_t tail = static_cast<std::uint32_t>(_mm_extract_epi32(second, 2));
    std::memcpy(o + 20, &tail, 4);
    if (mask != nullptr) std::memset(mask + x, 255, 8);
    covered += 8;
  }
  return covered + BlendPixels(row, x, n, rgb, mask);
}

bool HaveAvx2() {
  static const bool have = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return have;
}

std::size_t SampleBlendRow(const BlendRow& row, int n, std::uint8_t* rgb, std::uint8_t* mask) {
  return HaveAvx2() ? SampleBlendRowAvx2(row, n, rgb, mask)
                    : SampleBlendRowPortable(row, n, rgb, mask);
}

}  // namespace soi::render::detail
