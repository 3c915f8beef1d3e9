// The prefetcher's view of a sea container (host/sea): the tree links, viewpoints, subtree
// bounds and blob extents from its directory, and a decode callback that checks a blob against
// the index before the caller's decoder runs. Header-only, so soi::prefetch stays free of the
// codec; a program that includes it links soi::sea. Pure functions; thread-safe.
#pragma once

#include <utility>

#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/sea/container.hpp"

namespace soi::prefetch {

inline PrefetchTree FromSeaDirectory(const sea::SeaDirectory& directory) {
  PrefetchTree out;
  out.root = directory.header().root;
  out.nodes.reserve(directory.nodes().size());
  for (const sea::SeaNode& n : directory.nodes()) {
    PrefetchNode p;
    p.parent = n.tree.parent;
    p.children = n.tree.children;
    p.image = n.tree.image;
    p.position = n.tree.position;
    p.bounds = n.tree.bounds;
    if (n.blob != sea::kNoNode) {
      const sea::BlobRef& b = directory.blobs().at(static_cast<std::size_t>(n.blob));
      p.blob = {b.offset, b.size};
    }
    out.nodes.push_back(p);
  }
  return out;
}

// Checks the blob's size and CRC32C against the directory, then hands it to `decode` (null:
// the checked bytes are the image, for callers that decode later).
inline DecodeFn SeaBlobDecoder(const sea::SeaDirectory& directory, DecodeFn decode = nullptr) {
  return [&directory, decode = std::move(decode)](
             std::int32_t node, std::span<const std::uint8_t> bytes) -> Result<DecodedImage> {
    const std::int32_t blob = directory.node(node).blob;
    SOI_RETURN_IF_ERROR(directory.CheckBlob(blob, bytes));
    if (decode) return decode(node, bytes);
    return DecodedImage(std::make_shared<std::vector<std::uint8_t>>(bytes.begin(), bytes.end()));
  };
}

}  // namespace soi::prefetch
