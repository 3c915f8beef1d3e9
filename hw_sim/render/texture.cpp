#include "soi/hw_sim/render/texture.hpp"

#include <algorithm>
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace soi::sim {
namespace {

// Avalanching 32-bit integer mix (xorshift-multiply rounds): every input bit flips about half
// the output bits, so neighbouring lattice points look unrelated.
std::uint32_t Mix(std::uint32_t h) {
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}

double Quintic(double t) {
  return t * t * t * (t * (t * 6 - 15) + 10);
}

double Frac(double x) {
  return x - std::floor(x);
}

// The lattice hash split into its three terms, so that value noise computes each term once for
// the four corners of its cell (the sum is the same as LatticeValue's).
constexpr std::uint32_t kHashX = 0x8da6b343u, kHashY = 0xd8163841u, kHashSeed = 0xcb1ab31fu;

inline double HashToUnit(std::uint32_t h) {
  return Mix(h) * (1.0 / 4294967296.0);
}

// ValueNoise with the seed's hash term already computed.
#if defined(__SSE2__)
// Four 32-bit lanes times a constant, modulo 2^32 (SSE2 multiplies only lanes 0 and 2 at once).
inline __m128i MulLanes(__m128i a, std::uint32_t k) {
  const __m128i kk = _mm_set1_epi32(static_cast<int>(k));
  const __m128i even = _mm_mul_epu32(a, kk);
  const __m128i odd = _mm_mul_epu32(_mm_srli_epi64(a, 32), kk);
  return _mm_unpacklo_epi32(_mm_shuffle_epi32(even, _MM_SHUFFLE(0, 0, 2, 0)),
                            _mm_shuffle_epi32(odd, _MM_SHUFFLE(0, 0, 2, 0)));
}
// Mix on four lanes.
inline __m128i Mix4(__m128i h) {
  h = _mm_xor_si128(h, _mm_srli_epi32(h, 16));
  h = MulLanes(h, 0x7feb352du);
  h = _mm_xor_si128(h, _mm_srli_epi32(h, 15));
  h = MulLanes(h, 0x846ca68bu);
  return _mm_xor_si128(h, _mm_srli_epi32(h, 16));
}
// Lanes 0 and 1 as unsigned integers, times 2^-32 (exact: (int)(h ^ 2^31) + 2^31 == h).
inline __m128d ToUnit2(__m128i h) {
  const __m128d v =
      _mm_add_pd(_mm_cvtepi32_pd(_mm_xor_si128(h, _mm_set1_epi32(static_cast<int>(0x80000000u)))),
                 _mm_set1_pd(2147483648.0));
  return _mm_mul_pd(v, _mm_set1_pd(1.0 / 4294967296.0));
}
#endif

// floor(x) as an integer (x finite, |x| < 2^63): the same value as std::floor, without the
// library call.
inline std::int64_t FloorToInt(double x) {
  const auto i = static_cast<std::int64_t>(x);  // towards zero
  return static_cast<double>(i) > x ? i - 1 : i;
}

inline double ValueNoiseHashed(double x, double y, std::uint32_t seed_term) {
  const std::int64_t jx = FloorToInt(x), jy = FloorToInt(y);
  const auto fx = static_cast<double>(jx), fy = static_cast<double>(jy);
  const auto ix = static_cast<std::uint32_t>(jx);
  const auto iy = static_cast<std::uint32_t>(jy);
  const double tx = Quintic(x - fx), ty = Quintic(y - fy);
  const std::uint32_t hx0 = ix * kHashX, hx1 = (ix + 1u) * kHashX;
  const std::uint32_t hy0 = iy * kHashY ^ seed_term, hy1 = (iy + 1u) * kHashY ^ seed_term;
#if defined(__SSE2__)
  // The four corners' hashes at once (SSE2 is part of x86-64): lanes v00, v01, v10, v11. The
  // same integer and IEEE double operations as the scalar code, so the same bits.
  const __m128i h =
      Mix4(_mm_xor_si128(_mm_set_epi32(static_cast<int>(hx1), static_cast<int>(hx1),
                                       static_cast<int>(hx0), static_cast<int>(hx0)),
                         _mm_set_epi32(static_cast<int>(hy1), static_cast<int>(hy0),
                                       static_cast<int>(hy1), static_cast<int>(hy0))));
  const __m128d lo = ToUnit2(h), hi = ToUnit2(_mm_shuffle_epi32(h, _MM_SHUFFLE(1, 0, 3, 2)));
  // (a, b) = (v00, v01) + ((v10, v11) - (v00, v01)) * tx
  const __m128d ab = _mm_add_pd(lo, _mm_mul_pd(_mm_sub_pd(hi, lo), _mm_set1_pd(tx)));
  const double a = _mm_cvtsd_f64(ab), b = _mm_cvtsd_f64(_mm_unpackhi_pd(ab, ab));
#else
  const double v00 = HashToUnit(hx0 ^ hy0), v10 = HashToUnit(hx1 ^ hy0);
  const double v01 = HashToUnit(hx0 ^ hy1), v11 = HashToUnit(hx1 ^ hy1);
  const double a = v00 + (v10 - v00) * tx;
  const double b = v01 + (v11 - v01) * tx;
#endif
  return a + (b - a) * ty;
}

inline std::uint32_t SeedTerm(std::uint32_t seed) {
  return (seed + 1u) * kHashSeed;
}

}  // namespace

double LatticeValue(std::int64_t x, std::int64_t y, std::uint32_t seed) {
  const std::uint32_t h = static_cast<std::uint32_t>(x) * kHashX ^
                          static_cast<std::uint32_t>(y) * kHashY ^ SeedTerm(seed);
  return HashToUnit(h);
}

double ValueNoise(double x, double y, std::uint32_t seed) {
  return ValueNoiseHashed(x, y, SeedTerm(seed));
}

double Fbm(double x, double y, std::uint32_t seed, int octaves, double lacunarity, double gain) {
  double sum = 0, norm = 0, amp = 1, freq = 1;
  for (int o = 0; o < octaves; ++o) {
    // A different seed per octave, so octaves do not line up at the lattice origin.
    sum += amp * ValueNoiseHashed(x * freq, y * freq,
                                  SeedTerm(seed + 0x9e37u * static_cast<std::uint32_t>(o)));
    norm += amp;
    amp *= gain;
    freq *= lacunarity;
  }
  return norm > 0 ? sum / norm : 0.0;
}

double FilteredFbm(double x, double y, std::uint32_t seed, int octaves, double lacunarity,
                   double gain, double footprint) {
  double sum = 0, norm = 0, amp = 1, freq = 1;
  for (int o = 0; o < octaves; ++o) {
    const double cell = 1.0 / freq;
    // Weight of the octave's own signal: 1 for cells >= 2 footprints, 0 below one footprint.
    const double keep = footprint <= 0 ? 1.0 : std::clamp(cell / footprint - 1.0, 0.0, 1.0);
    double value = 0.5;
    if (keep > 0) {
      const double n = ValueNoiseHashed(x * freq, y * freq,
                                        SeedTerm(seed + 0x9e37u * static_cast<std::uint32_t>(o)));
      value = 0.5 + keep * (n - 0.5);
    }
    sum += amp * value;
    norm += amp;
    amp *= gain;
    freq *= lacunarity;
  }
  return norm > 0 ? sum / norm : 0.0;
}

double LayerMask(const scene::TextureLayer& l, double u, double v, double footprint) {
  const double s = l.scale;
  switch (l.kind) {
    case scene::TextureKind::kChecker: {
      const std::int64_t i = FloorToInt(u / s) + FloorToInt(v / s);
      return (i & 1) != 0 ? 1.0 : 0.0;
    }
    case scene::TextureKind::kNoise:
      return FilteredFbm(u / s, v / s, l.seed, 1, 2.0, 0.5, footprint / s);
    case scene::TextureKind::kFbm:
      return FilteredFbm(u / s, v / s, l.seed, l.octaves, l.lacunarity, l.gain, footprint / s);
    case scene::TextureKind::kBricks: {
      // Running bond: rows of height scale * aspect, every other row shifted by half a brick;
      // the mask is 1 on the mortar joints (mortar is the layer's colour).
      const double h = s * l.aspect;
      const double row = std::floor(v / h);
      const double shift = std::fmod(row, 2.0) != 0.0 ? 0.5 * s : 0.0;
      const double bu = Frac((u + shift) / s) * s;
      const double bv = (v / h - row) * h;
      const double half = 0.5 * l.mortar;
      const bool joint = bu < half || bu > s - half || bv < half || bv > h - half;
      return joint ? 1.0 : 0.0;
    }
    case scene::TextureKind::kWoodStripes: {
      // Stripes across u with period `scale`, their phase bent by low-frequency noise
      // (aspect = ring irregularity); the mask peaks on the dark late-wood rings.
      const double warp = l.aspect * Fbm(u / (4 * s), v / (16 * s), l.seed, 3, 2.0, 0.5);
      const double phase = u / s + 4.0 * warp;
      const double c = 0.5 + 0.5 * std::cos(2 * M_PI * phase);
      return c * c * c;
    }
  }
  return 0.0;
}

geom::Vec3d MaterialAlbedo(const scene::Material& m, double u, double v, double footprint) {
  geom::Vec3d c = m.diffuse;
  for (const auto& l : m.texture) {
    const double w = std::clamp(l.weight * LayerMask(l, u, v, footprint), 0.0, 1.0);
    c += w * (l.color - c);
  }
  return c;
}

}  // namespace soi::sim
