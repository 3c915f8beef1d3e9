// The prefetcher's view of a sea container (host/sea): the tree links, viewpoints, subtree
// bounds, blob extents, decoded sizes and residual references from its directory, and a decode
// callback that checks a blob against the index before the caller's decoder runs. Header-only;
// a program that includes it links soi::sea. Pure functions; thread-safe.
#pragma once

#include <utility>

#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/sea/container.hpp"

namespace soi::prefetch {

// What a cached node holds, so what the budget counts: its decoded image (the default, what the
// renderer draws from), or only its checked blob (SeaBlobDecoder without a decoder: a cache of
// compressed bytes for a caller that decodes on use).
enum class SeaMemory { kDecodedImage, kBlob };

inline PrefetchTree FromSeaDirectory(const sea::SeaDirectory& directory,
                                     SeaMemory held = SeaMemory::kDecodedImage) {
  PrefetchTree out;
  out.root = directory.header().root;
  out.nodes.reserve(directory.nodes().size());
  // Every stored image is decoded to RGB8 of the header's size, whatever its blob's size.
  const std::uint64_t decoded =
      std::uint64_t{directory.header().width} * std::uint64_t{directory.header().height} * 3;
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
      p.memory = held == SeaMemory::kDecodedImage ? decoded : b.size;
    }
    // The sea's residuals are predicted from a reference ancestor (sea::CheckTree), so the cut
    // holds the reference whenever the residual can be fetched.
    if (n.tree.kind == sea::NodeKind::kResidual) p.reference = n.tree.image_node;
    out.nodes.push_back(p);
  }
  return out;
}

// Checks the blob's size and CRC32C against the directory, then hands it to `decode` (null:
// the checked bytes are the image, for callers that decode later; build the tree with
// SeaMemory::kBlob then).
inline DecodeFn SeaBlobDecoder(const sea::SeaDirectory& directory, DecodeFn decode = nullptr) {
  return [&directory, decode = std::move(decode)](
             std::int32_t node, std::span<const std::uint8_t> bytes,
             const DecodedImage& reference) -> Result<DecodedImage> {
    const std::int32_t blob = directory.node(node).blob;
    SOI_RETURN_IF_ERROR(directory.CheckBlob(blob, bytes));
    if (decode) return decode(node, bytes, reference);
    return DecodedImage(std::make_shared<std::vector<std::uint8_t>>(bytes.begin(), bytes.end()));
  };
}

}  // namespace soi::prefetch
