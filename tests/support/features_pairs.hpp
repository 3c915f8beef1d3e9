// Correspondences per image pair by viewpoint distance, for the globalization's tests and bench:
// the paper's claim that globalized features reach further than one tracking path.
#pragma once

#include <algorithm>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "soi/host/features/globalize.hpp"

namespace soi::features::testing {

// Mean correspondences (features seen in both) per image pair in each viewpoint-distance band
// [k * band, (k + 1) * band); images by id, `at[id]` their place on the plane. `one_path`: only
// the features of one source's tree count for a pair (the most of any source): single-path
// tracking, where a correspondence is what one track carried from one image to the other (an
// ungrouped set counts a scene point once per source).
inline std::vector<double> PairsByDistance(const std::vector<geom::Vec2d>& at,
                                           const FeatureSet& set, double band, int bands,
                                           bool one_path = false) {
  const auto band_of = [&](std::size_t a, std::size_t b) {
    return static_cast<int>((at[a] - at[b]).norm() / band);
  };
  std::vector<double> pairs(static_cast<std::size_t>(bands), 0), count(pairs.size(), 0);
  for (std::size_t a = 0; a < at.size(); ++a) {
    for (std::size_t b = a + 1; b < at.size(); ++b) {
      const int k = band_of(a, b);
      if (k < bands) pairs[static_cast<std::size_t>(k)] += 1;
    }
  }
  // (pair, source) -> count; then the most of any source per pair.
  std::unordered_map<std::uint64_t, std::unordered_map<std::uint64_t, int>> per_pair;
  for (const GlobalFeature& f : set.features) {
    for (std::size_t i = 0; i < f.observations.size(); ++i) {
      for (std::size_t j = i + 1; j < f.observations.size(); ++j) {
        const auto a = static_cast<std::uint64_t>(f.observations[i].image);
        const auto b = static_cast<std::uint64_t>(f.observations[j].image);
        if (band_of(a, b) >= bands) continue;
        ++per_pair[(a << 32) | b][one_path ? static_cast<std::uint64_t>(f.source) : 0];
      }
    }
  }
  for (const auto& [ab, by_source] : per_pair) {
    int most = 0;
    for (const auto& [src, n] : by_source) most = std::max(most, n);
    const int k = band_of(ab >> 32, ab & 0xffffffffu);
    count[static_cast<std::size_t>(k)] += most;
  }
  for (std::size_t k = 0; k < count.size(); ++k) {
    if (pairs[k] > 0) count[k] /= pairs[k];
  }
  return count;
}

}  // namespace soi::features::testing
