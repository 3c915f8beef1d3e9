#include "blend_kernel.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cstddef>
#include <cstring>

namespace soi::render::detail {

namespace {

constexpr std::uint32_t kLo = 0x00ff00ffu;
constexpr int kPrefetchTexels = 64;

// Pixel x's coordinates in source k.
inline void Coord(const BlendRow& row, int k, int x, float* fx, float* fy) {
  const int b = x / LinearBlocks::kBlock;
  if (row.linear != nullptr && row.linear[b] != 0) {
    const float* p = row.params + std::ptrdiff_t{12} * b + std::ptrdiff_t{4} * k;
    const float u = static_cast<float>(x - b * LinearBlocks::kBlock);
    *fx = p[0] + u * p[1];
    *fy = p[2] + u * p[3];
    return;
  }
  *fx = row.map_x[k][x];
  *fy = row.map_y[k][x];
}

// One pixel, the reference both implementations share: returns the packed RGB (0 when no
// source covers it) and whether any did.
inline bool BlendPixel(const BlendRow& row, int x, std::uint32_t* rgb) {
  std::uint32_t texel[3] = {0, 0, 0};
  int hit_mask = 0;
  for (int k = 0; k < row.sources; ++k) {
    float fx = 0, fy = 0;
    Coord(row, k, x, &fx, &fy);
    if (SampleTexture(*row.textures[k], fx, fy, &texel[k])) {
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
    std::uint8_t* px = rgb + std::ptrdiff_t{3} * x;
    px[0] = static_cast<std::uint8_t>(c);
    px[1] = static_cast<std::uint8_t>(c >> 8);
    px[2] = static_cast<std::uint8_t>(c >> 16);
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

// The two horizontal taps of four pixels, gathered as one 64-bit word each (a texel and its
// right neighbour): half the loads of gathering every tap alone. Returns the 16-bit channels of
// the left taps in *a and the right ones in *b, pixels (0, 1 | 2, 3) of the four.
SOI_AVX2 inline void Taps4(const int* base, __m128i idx, __m256i* a, __m256i* b) {
  const __m256i g = _mm256_i32gather_epi64(reinterpret_cast<const long long*>(base), idx, 4);
  const __m256i z = _mm256_setzero_si256();
  const __m256i u0 = _mm256_unpacklo_epi8(g, z);  // pixels 0 | 2: left, right taps
  const __m256i u1 = _mm256_unpackhi_epi8(g, z);  // pixels 1 | 3
  *a = _mm256_unpacklo_epi64(u0, u1);
  *b = _mm256_unpackhi_epi64(u0, u1);
}

// Texels q[r] of 16 in a row, r in 0..15 per lane (high: r >= 8).
SOI_AVX2 inline __m256i Pick(const int* q, __m256i r, __m256i high) {
  const __m256i lo8 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q));
  const __m256i hi8 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q + 8));
  return _mm256_blendv_epi8(_mm256_permutevar8x32_epi32(lo8, r),
                            _mm256_permutevar8x32_epi32(hi8, r), high);
}

// Eight bilinear samples of one texture at 1/128-pixel coordinates (X, Y, lanes of invalid
// pixels zeroed beforehand), as 16-bit channels: lo holds pixels 0, 1 | 2, 3 and hi 4, 5 | 6, 7
// (undone by the final pack's permute).
SOI_AVX2 inline void Bilinear8(const Texture& t, __m256i X, __m256i Y, __m256i* lo, __m256i* hi) {
  const __m256i m127 = _mm256_set1_epi32(127);
  const __m256i stride = _mm256_set1_epi32(static_cast<int>(t.stride));
  const __m256i idx = _mm256_add_epi32(_mm256_mullo_epi32(_mm256_srli_epi32(Y, 7), stride),
                                       _mm256_srli_epi32(X, 7));
  const int* base = reinterpret_cast<const int*>(t.texels.data());
  const int* below = base + t.stride;
  __m256i a0, b0, a1, b1, c0, d0, c1, d1;
  // Where the eight pixels' taps lie on one texel row within 16 texels (a warp close to the
  // identity, most blocks), two plain loads per row and a permute replace the gathers.
  const __m256i xi = _mm256_srli_epi32(X, 7), yi = _mm256_srli_epi32(Y, 7);
  const __m256i y0 = _mm256_permutevar8x32_epi32(yi, _mm256_setzero_si256());
  const __m256i x0 = _mm256_min_epi32(_mm256_permutevar8x32_epi32(xi, _mm256_setzero_si256()),
                                      _mm256_permutevar8x32_epi32(xi, _mm256_set1_epi32(7)));
  const __m256i rel = _mm256_sub_epi32(xi, x0);
  const __m256i off =
      _mm256_or_si256(_mm256_xor_si256(_mm256_cmpeq_epi32(yi, y0), _mm256_set1_epi32(-1)),
                      _mm256_or_si256(_mm256_cmpgt_epi32(rel, _mm256_set1_epi32(14)),
                                      _mm256_cmpgt_epi32(_mm256_setzero_si256(), rel)));
  if (_mm256_testz_si256(off, off)) {
    const int* p = base + _mm256_extract_epi32(idx, 0) -
                   (_mm256_extract_epi32(xi, 0) - _mm256_extract_epi32(x0, 0));
    // The texels of the blocks a few ahead on the same rows: the loads stall on memory else.
    _mm_prefetch(reinterpret_cast<const char*>(p + kPrefetchTexels), _MM_HINT_T0);
    _mm_prefetch(reinterpret_cast<const char*>(p + t.stride + kPrefetchTexels), _MM_HINT_T0);
    const __m256i r1 = _mm256_add_epi32(rel, _mm256_set1_epi32(1));
    const __m256i hi0 = _mm256_cmpgt_epi32(rel, _mm256_set1_epi32(7));
    const __m256i hi1 = _mm256_cmpgt_epi32(r1, _mm256_set1_epi32(7));
    const __m256i p00 = Pick(p, rel, hi0), p01 = Pick(p, r1, hi1);
    const __m256i p10 = Pick(p + t.stride, rel, hi0), p11 = Pick(p + t.stride, r1, hi1);
    // The gathers' layout: 16-bit channels of pixels 0..3, then 4..7.
    a0 = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(p00));
    a1 = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(p00, 1));
    b0 = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(p01));
    b1 = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(p01, 1));
    c0 = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(p10));
    c1 = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(p10, 1));
    d0 = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(p11));
    d1 = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(p11, 1));
  } else {
    const __m128i idx_l = _mm256_castsi256_si128(idx), idx_h = _mm256_extracti128_si256(idx, 1);
    Taps4(base, idx_l, &a0, &b0);
    Taps4(base, idx_h, &a1, &b1);
    Taps4(below, idx_l, &c0, &d0);
    Taps4(below, idx_h, &c1, &d1);
  }
  // Each pixel's weight in both 16-bit halves of its word, then in all four of its channels.
  const __m256i ax = _mm256_and_si256(X, m127), ay = _mm256_and_si256(Y, m127);
  const __m256i ax2 = _mm256_or_si256(ax, _mm256_slli_epi32(ax, 16));
  const __m256i ay2 = _mm256_or_si256(ay, _mm256_slli_epi32(ay, 16));
  const __m256i first = _mm256_setr_epi32(0, 0, 1, 1, 2, 2, 3, 3);
  const __m256i second = _mm256_setr_epi32(4, 4, 5, 5, 6, 6, 7, 7);
  const __m256i axl = _mm256_permutevar8x32_epi32(ax2, first);
  const __m256i axh = _mm256_permutevar8x32_epi32(ax2, second);
  const __m256i ayl = _mm256_permutevar8x32_epi32(ay2, first);
  const __m256i ayh = _mm256_permutevar8x32_epi32(ay2, second);
  *lo = Lerp16(Lerp16(a0, b0, axl), Lerp16(c0, d0, axl), ayl);
  *hi = Lerp16(Lerp16(a1, b1, axh), Lerp16(c1, d1, axh), ayh);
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
  const __m256 iota = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    __m256i X[3], Y[3];
    int all = 0xff, any = 0;
    const int b = x / LinearBlocks::kBlock;
    const float* lin =
        row.linear != nullptr && row.linear[b] != 0 ? row.params + std::ptrdiff_t{12} * b : nullptr;
    for (int k = 0; k < ns; ++k) {
      __m256 fx, fy;
      if (lin != nullptr) {
        // Coord's arithmetic (this file is compiled without contraction into FMA).
        const float* lk = lin + std::ptrdiff_t{4} * k;
        fx = _mm256_add_ps(_mm256_set1_ps(lk[0]), _mm256_mul_ps(iota, _mm256_set1_ps(lk[1])));
        fy = _mm256_add_ps(_mm256_set1_ps(lk[2]), _mm256_mul_ps(iota, _mm256_set1_ps(lk[3])));
      } else {
        fx = _mm256_loadu_ps(row.map_x[k] + x);
        fy = _mm256_loadu_ps(row.map_y[k] + x);
      }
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
      std::memset(rgb + std::ptrdiff_t{3} * x, 0, 24);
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
    // The pack interleaves the halves by 128-bit lane: pixels 0 1 4 5 | 2 3 6 7, reordered.
    const __m256i rgba = _mm256_permute4x64_epi64(
        _mm256_packus_epi16(_mm256_srli_epi16(acc_l, 8), _mm256_srli_epi16(acc_h, 8)), 0xd8);
    const __m256i packed = _mm256_shuffle_epi8(rgba, to_rgb);
    std::uint8_t* o = rgb + std::ptrdiff_t{3} * x;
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
