// The console's static files (cart/console/web/), built into the binary by soi_embed_files
// (cart/console/SoiEmbedFiles.cmake). Immutable data: thread-safe.
#pragma once

#include <span>
#include <string_view>

namespace soi::cart::console {

struct EmbeddedFile {
  std::string_view path;          // relative to cart/console/web/, '/'-separated: "js/app.mjs"
  std::string_view content_type;  // from the extension: "text/html; charset=utf-8"
  std::string_view bytes;
};

// Sorted by path.
std::span<const EmbeddedFile> EmbeddedAssets();
// The file at `path`, or nullptr.
const EmbeddedFile* FindAsset(std::string_view path);

}  // namespace soi::cart::console
