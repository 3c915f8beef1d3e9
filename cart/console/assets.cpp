#include "soi/cart/console/assets.hpp"

#include <algorithm>

namespace soi::cart::console {

const EmbeddedFile* FindAsset(std::string_view path) {
  const std::span<const EmbeddedFile> files = EmbeddedAssets();
  const auto it =
      std::lower_bound(files.begin(), files.end(), path,
                       [](const EmbeddedFile& f, std::string_view p) { return f.path < p; });
  return it != files.end() && it->path == path ? &*it : nullptr;
}

}  // namespace soi::cart::console
