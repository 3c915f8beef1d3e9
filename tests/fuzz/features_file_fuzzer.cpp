// Fuzzes the features file decoder (`soi features` output, read by `soi render`): whatever
// decodes must satisfy the file's own rules and encode back to the same bytes.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <unordered_set>

#include "soi/host/features/features_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  auto file = soi::features::DecodeFeatures(bytes);
  if (!file.ok()) {
    if (file.status().message().empty()) std::abort();
    return 0;
  }
  std::unordered_set<soi::nav::SampleId> ids;
  for (const auto& im : file->images) ids.insert(im.id);
  for (const auto& f : file->set.features) {
    for (std::size_t k = 0; k < f.observations.size(); ++k) {
      const auto& o = f.observations[k];
      if (ids.count(o.image) == 0 || !std::isfinite(o.x) || !std::isfinite(o.y)) std::abort();
      if (k > 0 && !(f.observations[k - 1].image < o.image)) std::abort();
    }
  }
  const auto again = soi::features::EncodeFeatures(*file);
  if (again.size() != size || !std::equal(again.begin(), again.end(), data)) std::abort();
  return 0;
}
