// Test trees for the prefetcher: a binary tree over viewpoints by median splits, shaped like the
// sea's tree (each parent at the viewpoint of one child's image, that child a placeholder, every
// image stored once at its highest node, references every L-th level), and a real file holding
// a blob per stored node: a header (magic, node, size, CRC32C of the payload) and a payload.
// Helpers for tests and benchmarks; plain functions, thread-safe.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "soi/common/dataset/crc32c.hpp"
#include "soi/host/prefetch/prefetcher.hpp"

namespace soi::prefetch::testing {

inline constexpr std::uint32_t kBlobMagic = 0x424f4953;  // "SIOB"
inline constexpr std::size_t kBlobHeader = 20;           // magic, node, size (u64), crc

struct Built {
  PrefetchTree tree;
  std::vector<bool> reference;  // per node: stores a reference (I-frame) image
};

namespace detail {
inline std::int32_t Build(std::vector<std::uint32_t> images,
                          const std::vector<geom::Vec2d>& viewpoints, PrefetchTree& tree) {
  const auto id = static_cast<std::int32_t>(tree.nodes.size());
  tree.nodes.emplace_back();
  std::array<double, 4> b{1e300, 1e300, -1e300, -1e300};
  geom::Vec2d centroid = geom::Vec2d::Zero();
  for (std::uint32_t i : images) {
    const geom::Vec2d& p = viewpoints[i];
    b = {std::min(b[0], p.x()), std::min(b[1], p.y()), std::max(b[2], p.x()),
         std::max(b[3], p.y())};
    centroid += p;
  }
  centroid /= static_cast<double>(images.size());
  tree.nodes[static_cast<std::size_t>(id)].bounds = b;
  if (images.size() == 1) {
    tree.nodes[static_cast<std::size_t>(id)].image = images[0];
    tree.nodes[static_cast<std::size_t>(id)].position = viewpoints[images[0]];
    return id;
  }
  const bool by_x = b[2] - b[0] >= b[3] - b[1];
  std::sort(images.begin(), images.end(), [&](std::uint32_t a, std::uint32_t c) {
    const double ka = by_x ? viewpoints[a].x() : viewpoints[a].y();
    const double kc = by_x ? viewpoints[c].x() : viewpoints[c].y();
    return ka != kc ? ka < kc : a < c;
  });
  const std::size_t half = images.size() / 2;
  std::vector<std::uint32_t> left(images.begin(), images.begin() + static_cast<long>(half));
  std::vector<std::uint32_t> right(images.begin() + static_cast<long>(half), images.end());
  const std::int32_t l = Build(std::move(left), viewpoints, tree);
  const std::int32_t r = Build(std::move(right), viewpoints, tree);
  PrefetchNode& node = tree.nodes[static_cast<std::size_t>(id)];
  node.children = {l, r};
  tree.nodes[static_cast<std::size_t>(l)].parent = id;
  tree.nodes[static_cast<std::size_t>(r)].parent = id;
  // The parent takes the image of the child whose viewpoint is nearer the centre (a half-edge
  // collapse keeps one end of the edge).
  const auto& pl = tree.nodes[static_cast<std::size_t>(l)];
  const auto& pr = tree.nodes[static_cast<std::size_t>(r)];
  const bool take_left = (pl.position - centroid).norm() <= (pr.position - centroid).norm();
  node.image = take_left ? pl.image : pr.image;
  node.position = take_left ? pl.position : pr.position;
  return id;
}
}  // namespace detail

// blob_size(node, level, is_reference): payload bytes of a stored node. memory_per_blob_byte: the
// decoded image's size over the blob's (1: the test image is its blob). A residual's reference is
// its nearest reference ancestor, as in the sea's tree.
inline Built BuildMedianTree(const std::vector<geom::Vec2d>& viewpoints, int levels_per_reference,
                             const std::function<std::uint64_t(std::int32_t, int, bool)>& blob_size,
                             std::uint64_t memory_per_blob_byte = 1) {
  Built out;
  std::vector<std::uint32_t> all(viewpoints.size());
  std::iota(all.begin(), all.end(), 0u);
  out.tree.root = detail::Build(std::move(all), viewpoints, out.tree);
  const std::size_t n = out.tree.nodes.size();
  out.reference.assign(n, false);
  // Stored at the highest node: walk down from the root, the first node with an image stores it.
  std::vector<bool> stored(viewpoints.size(), false);
  std::vector<std::pair<std::int32_t, int>> stack{{out.tree.root, 0}};
  while (!stack.empty()) {
    auto [i, level] = stack.back();
    stack.pop_back();
    PrefetchNode& node = out.tree.nodes[static_cast<std::size_t>(i)];
    if (!stored[node.image]) {
      stored[node.image] = true;
      const bool ref = level % levels_per_reference == 0;
      out.reference[static_cast<std::size_t>(i)] = ref;
      node.blob.size = kBlobHeader + blob_size(i, level, ref);
      node.memory = node.blob.size * memory_per_blob_byte;
      if (!ref) {
        std::int32_t a = node.parent;
        while (!out.reference[static_cast<std::size_t>(a)]) {
          a = out.tree.nodes[static_cast<std::size_t>(a)].parent;
        }
        node.reference = a;
      }
    }
    for (std::int32_t c : node.children) {
      if (c != kNoNode) stack.push_back({c, level + 1});
    }
  }
  return out;
}

// Writes the blobs of every stored node, in node order, and sets their offsets. Payload bytes
// come from a fixed generator seeded per node (incompressible, like coded image data).
inline bool WriteTreeFile(const std::filesystem::path& path, PrefetchTree& tree) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return false;
  std::uint64_t offset = 0;
  std::vector<std::uint8_t> blob;
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    NodeBlob& b = tree.nodes[i].blob;
    if (b.size == 0) continue;
    b.offset = offset;
    blob.assign(b.size, 0);
    std::uint64_t x = 0x9E3779B97F4A7C15ull ^ (i * 0xBF58476D1CE4E5B9ull);
    for (std::size_t k = kBlobHeader; k < b.size; ++k) {
      x ^= x << 13;
      x ^= x >> 7;
      x ^= x << 17;
      blob[k] = static_cast<std::uint8_t>(x >> 32);
    }
    const std::uint32_t magic = kBlobMagic;
    const auto node = static_cast<std::int32_t>(i);
    const std::uint64_t size = b.size;
    const std::uint32_t crc = dataset::Crc32c(blob.data() + kBlobHeader, b.size - kBlobHeader);
    std::memcpy(blob.data(), &magic, 4);
    std::memcpy(blob.data() + 4, &node, 4);
    std::memcpy(blob.data() + 8, &size, 8);
    std::memcpy(blob.data() + 16, &crc, 4);
    out.write(reinterpret_cast<const char*>(blob.data()), static_cast<std::streamsize>(b.size));
    offset += b.size;
  }
  return static_cast<bool>(out);
}

// The decode of a test blob: checks the header and the CRC; the image is the blob's size. A
// residual's image is the reference's (a number) plus its own, so a missing reference fails.
inline Result<DecodedImage> DecodeTestBlob(std::int32_t node, std::span<const std::uint8_t> bytes,
                                           const DecodedImage& reference) {
  if (bytes.size() < kBlobHeader) {
    return Corrupt("blob of " + std::to_string(bytes.size()) + " bytes: expected at least " +
                   std::to_string(kBlobHeader) + " (the header)");
  }
  std::uint32_t magic = 0, crc = 0;
  std::int32_t id = 0;
  std::uint64_t size = 0;
  std::memcpy(&magic, bytes.data(), 4);
  std::memcpy(&id, bytes.data() + 4, 4);
  std::memcpy(&size, bytes.data() + 8, 8);
  std::memcpy(&crc, bytes.data() + 16, 4);
  if (magic != kBlobMagic) return Corrupt("byte 0: bad magic");
  if (id != node) {
    return Corrupt("byte 4: blob of node " + std::to_string(id) + ", expected " +
                   std::to_string(node));
  }
  if (size != bytes.size()) return Corrupt("byte 8: blob size does not match its extent");
  if (dataset::Crc32c(bytes.data() + kBlobHeader, bytes.size() - kBlobHeader) != crc) {
    return Corrupt("byte 16: payload CRC mismatch");
  }
  (void)reference;
  return DecodedImage(std::make_shared<std::uint64_t>(size));
}

// DecodeTestBlob that also requires the reference of every node of `tree` that has one: a
// FailedPrecondition naming the node when the cut hands it none.
inline DecodeFn ReferenceCheckingDecoder(const PrefetchTree& tree) {
  std::vector<std::int32_t> refs;
  for (const PrefetchNode& n : tree.nodes) refs.push_back(n.reference);
  return [refs](std::int32_t node, std::span<const std::uint8_t> bytes,
                const DecodedImage& reference) -> Result<DecodedImage> {
    if (refs.at(static_cast<std::size_t>(node)) != kNoNode && !reference) {
      return FailedPrecondition("node " + std::to_string(node) + " decoded without its reference");
    }
    return DecodeTestBlob(node, bytes, reference);
  };
}

}  // namespace soi::prefetch::testing
