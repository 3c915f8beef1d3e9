#include "soi/host/sea/container.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "soi/common/core/text.hpp"
#include "soi/common/dataset/crc32c.hpp"

namespace soi::sea {
namespace {

// Little-endian writes and reads at fixed offsets.
template <typename T>
void Put(std::uint8_t* p, T v) {
  static_assert(std::is_trivially_copyable_v<T>);
  std::memcpy(p, &v, sizeof(T));  // the formats are little-endian and so is every target here
}
template <typename T>
T Get(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

// Header field offsets.
enum : std::size_t {
  kHMagic = 0,
  kHVersion = 8,
  kHHeaderSize = 12,
  kHNodeCount = 16,
  kHBlobCount = 20,
  kHCodec = 24,
  kHPredictor = 25,
  kHLevels = 26,
  kHWidth = 28,
  kHHeight = 32,
  kHRoot = 36,
  kHBlobsOffset = 40,
  kHBlobsSize = 48,
  kHTableOffset = 56,
  kHIndexOffset = 64,
  kHMetaOffset = 72,
  kHMetaSize = 80,
  kHReserved = 88,
  kHCrc = 92,
};

// Node record field offsets.
enum : std::size_t {
  kNParent = 0,
  kNChild0 = 4,
  kNChild1 = 8,
  kNLevel = 12,
  kNKind = 14,
  kNFlags = 15,
  kNImage = 16,
  kNFrame = 20,
  kNImageNode = 28,
  kNBlob = 32,
  kNPosition = 36,
  kNPose = 52,
  kNOffset = 108,
  kNBounds = 132,
  kNCrc = 164,
};

const char* HeaderFieldAt(std::size_t o) {
  if (o < 8) return "magic";
  if (o < 12) return "format_version";
  if (o < 16) return "header_size";
  if (o < 20) return "node_count";
  if (o < 24) return "blob_count";
  if (o < 25) return "codec";
  if (o < 26) return "predictor";
  if (o < 28) return "levels_per_reference";
  if (o < 32) return "width";
  if (o < 36) return "height";
  if (o < 40) return "root";
  if (o < 48) return "blobs_offset";
  if (o < 56) return "blobs_size";
  if (o < 64) return "table_offset";
  if (o < 72) return "index_offset";
  if (o < 80) return "metadata_offset";
  if (o < 88) return "metadata_size";
  if (o < 92) return "reserved";
  return "header_crc";
}

}  // namespace

std::string NodeFieldAt(std::size_t o) {
  static const char* pose[7] = {"pose.tx", "pose.ty", "pose.tz", "pose.qw",
                                "pose.qx", "pose.qy", "pose.qz"};
  static const char* bounds[4] = {"bounds.min_x", "bounds.min_y", "bounds.max_x", "bounds.max_y"};
  if (o < 4) return "parent";
  if (o < 8) return "children[0]";
  if (o < 12) return "children[1]";
  if (o < 14) return "level";
  if (o < 15) return "kind";
  if (o < 16) return "flags";
  if (o < 20) return "image";
  if (o < 28) return "frame_number";
  if (o < 32) return "image_node";
  if (o < 36) return "blob";
  if (o < 44) return "position.x";
  if (o < 52) return "position.y";
  if (o < 108) return pose[(o - kNPose) / 8];
  if (o < 132) return "offset[" + std::to_string((o - kNOffset) / 4) + "]";
  if (o < 164) return bounds[(o - kNBounds) / 8];
  return "record_crc";
}

std::array<std::uint8_t, kSeaHeaderSize> EncodeHeader(const SeaHeader& h) {
  std::array<std::uint8_t, kSeaHeaderSize> b{};
  std::memcpy(b.data() + kHMagic, kSeaMagic.data(), kSeaMagic.size());
  Put<std::uint32_t>(b.data() + kHVersion, h.format_version);
  Put<std::uint32_t>(b.data() + kHHeaderSize, kSeaHeaderSize);
  Put<std::uint32_t>(b.data() + kHNodeCount, h.node_count);
  Put<std::uint32_t>(b.data() + kHBlobCount, h.blob_count);
  b[kHCodec] = static_cast<std::uint8_t>(h.codec);
  b[kHPredictor] = static_cast<std::uint8_t>(h.predictor);
  Put<std::uint16_t>(b.data() + kHLevels, h.levels_per_reference);
  Put<std::uint32_t>(b.data() + kHWidth, h.width);
  Put<std::uint32_t>(b.data() + kHHeight, h.height);
  Put<std::int32_t>(b.data() + kHRoot, h.root);
  Put<std::uint64_t>(b.data() + kHBlobsOffset, h.blobs_offset);
  Put<std::uint64_t>(b.data() + kHBlobsSize, h.blobs_size);
  Put<std::uint64_t>(b.data() + kHTableOffset, h.table_offset);
  Put<std::uint64_t>(b.data() + kHIndexOffset, h.index_offset);
  Put<std::uint64_t>(b.data() + kHMetaOffset, h.metadata_offset);
  Put<std::uint64_t>(b.data() + kHMetaSize, h.metadata_size);
  Put<std::uint32_t>(b.data() + kHCrc, dataset::Crc32c(b.data(), kHCrc));
  return b;
}

Result<SeaHeader> ParseHeader(std::span<const std::uint8_t> b, const std::string& source) {
  auto bad = [&](std::size_t byte, const std::string& what) {
    return Corrupt(source + ": header byte " + std::to_string(byte) + " (" + HeaderFieldAt(byte) +
                   "): " + what);
  };
  if (b.size() < kSeaHeaderSize) {
    return Corrupt(source + ": truncated: " + std::to_string(b.size()) +
                   " bytes, a container starts with a " + std::to_string(kSeaHeaderSize) +
                   "-byte header");
  }
  if (std::memcmp(b.data(), kSeaMagic.data(), kSeaMagic.size()) != 0)
    return Corrupt(source + ": not a sea-of-images container (magic 'SOI-SEA\\0' expected)");
  const std::uint32_t crc = Get<std::uint32_t>(b.data() + kHCrc);
  if (dataset::Crc32c(b.data(), kHCrc) != crc) {
    const std::int64_t at = dataset::LocateSingleByteError(b.subspan(0, kHCrc), crc);
    if (at >= 0 && at < static_cast<std::int64_t>(kHCrc))
      return bad(static_cast<std::size_t>(at), "fails the header CRC32C (damaged byte)");
    return Corrupt(source + ": header fails its CRC32C (bytes 0.." + std::to_string(kHCrc + 3) +
                   ")");
  }
  SeaHeader h;
  h.format_version = Get<std::uint32_t>(b.data() + kHVersion);
  if (h.format_version != kSeaFormatVersion) {
    return Unsupported(source + ": format version " + std::to_string(h.format_version) +
                       ", this reader knows version " + std::to_string(kSeaFormatVersion));
  }
  if (Get<std::uint32_t>(b.data() + kHHeaderSize) != kSeaHeaderSize)
    return bad(kHHeaderSize, "expected " + std::to_string(kSeaHeaderSize));
  h.node_count = Get<std::uint32_t>(b.data() + kHNodeCount);
  h.blob_count = Get<std::uint32_t>(b.data() + kHBlobCount);
  if (h.node_count == 0 || h.node_count > kSeaMaxNodes) {
    return bad(kHNodeCount, "expected 1.." + std::to_string(kSeaMaxNodes) + ", got " +
                                std::to_string(h.node_count));
  }
  if (h.blob_count == 0 || h.blob_count > h.node_count)
    return bad(kHBlobCount, "expected 1..node_count, got " + std::to_string(h.blob_count));
  if (b[kHCodec] > 1) return bad(kHCodec, "expected 0 (jpeg) or 1 (jxl)");
  h.codec = static_cast<Codec>(b[kHCodec]);
  if (b[kHPredictor] > 1) return bad(kHPredictor, "expected 0 (differencing) or 1 (proxy-warp)");
  h.predictor = static_cast<PredictorKind>(b[kHPredictor]);
  h.levels_per_reference = Get<std::uint16_t>(b.data() + kHLevels);
  if (h.levels_per_reference == 0) return bad(kHLevels, "expected at least 1");
  h.width = Get<std::uint32_t>(b.data() + kHWidth);
  h.height = Get<std::uint32_t>(b.data() + kHHeight);
  if (h.width == 0 || h.height == 0 || h.width > 16384 || h.height > 16384) {
    return bad(kHWidth, "image size " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                            " out of range 1..16384");
  }
  h.root = Get<std::int32_t>(b.data() + kHRoot);
  if (h.root < 0 || static_cast<std::uint32_t>(h.root) >= h.node_count)
    return bad(kHRoot, "root " + std::to_string(h.root) + " is not a node");
  h.blobs_offset = Get<std::uint64_t>(b.data() + kHBlobsOffset);
  h.blobs_size = Get<std::uint64_t>(b.data() + kHBlobsSize);
  h.table_offset = Get<std::uint64_t>(b.data() + kHTableOffset);
  h.index_offset = Get<std::uint64_t>(b.data() + kHIndexOffset);
  h.metadata_offset = Get<std::uint64_t>(b.data() + kHMetaOffset);
  h.metadata_size = Get<std::uint64_t>(b.data() + kHMetaSize);
  if (h.blobs_offset != kSeaHeaderSize) return bad(kHBlobsOffset, "expected 96");
  if (h.blobs_size > (std::uint64_t{1} << 48)) return bad(kHBlobsSize, "implausibly large");
  if (h.table_offset != h.blobs_offset + h.blobs_size) {
    return bad(kHTableOffset, "expected blobs_offset + blobs_size = " +
                                  std::to_string(h.blobs_offset + h.blobs_size));
  }
  if (h.index_offset != h.table_offset + std::uint64_t{h.node_count} * kSeaNodeRecordSize)
    return bad(kHIndexOffset, "expected the end of the node table");
  if (h.metadata_offset != h.index_offset + std::uint64_t{h.blob_count} * kSeaIndexEntrySize)
    return bad(kHMetaOffset, "expected the end of the blob index");
  if (h.metadata_size > kSeaMaxMetadataBytes)
    return bad(kHMetaSize, "more than " + std::to_string(kSeaMaxMetadataBytes) + " bytes");
  if (Get<std::uint32_t>(b.data() + kHReserved) != 0) return bad(kHReserved, "expected 0");
  return h;
}

std::int32_t SeaDirectory::OwnerOfImage(std::uint32_t image) const {
  return image < owners_.size() ? owners_[image] : kNoNode;
}

Status SeaDirectory::CheckBlob(std::int32_t blob, std::span<const std::uint8_t> bytes) const {
  if (blob < 0 || static_cast<std::size_t>(blob) >= blobs_.size())
    return InvalidArgument(source_ + ": no blob " + std::to_string(blob));
  const BlobRef& r = blobs_[static_cast<std::size_t>(blob)];
  const std::string where = source_ + ": blob " + std::to_string(blob) + " of node " +
                            std::to_string(r.node) + " (file bytes " + std::to_string(r.offset) +
                            ".." + std::to_string(r.offset + r.size) + ")";
  if (bytes.size() != r.size) {
    return Corrupt(where + ": " + std::to_string(bytes.size()) + " bytes, the index says " +
                   std::to_string(r.size));
  }
  if (dataset::Crc32c(bytes) != r.crc32c)
    return Corrupt(where + ": fails its CRC32C (stored " + Hex(r.crc32c) + ")");
  return Status::Ok();
}

Result<SeaDirectory> SeaDirectory::Parse(const SeaHeader& h, std::span<const std::uint8_t> table,
                                         std::span<const std::uint8_t> index,
                                         std::span<const std::uint8_t> meta,
                                         const std::string& source) {
  SeaDirectory d;
  d.header_ = h;
  d.source_ = source;
  if (table.size() != std::size_t{h.node_count} * kSeaNodeRecordSize) {
    return Corrupt(source + ": node table is " + std::to_string(table.size()) +
                   " bytes, expected " +
                   std::to_string(std::size_t{h.node_count} * kSeaNodeRecordSize));
  }
  if (index.size() != std::size_t{h.blob_count} * kSeaIndexEntrySize) {
    return Corrupt(source + ": blob index is " + std::to_string(index.size()) +
                   " bytes, expected " +
                   std::to_string(std::size_t{h.blob_count} * kSeaIndexEntrySize));
  }
  const auto n = static_cast<std::int32_t>(h.node_count);
  d.nodes_.resize(h.node_count);
  for (std::int32_t k = 0; k < n; ++k) {
    const std::size_t base = static_cast<std::size_t>(k) * kSeaNodeRecordSize;
    const std::uint8_t* p = table.data() + base;
    const std::string at = source + ": node " + std::to_string(k) + " (file byte ";
    auto bad = [&](std::size_t off, const std::string& what) {
      return Corrupt(at + std::to_string(h.table_offset + base + off) + ", " + NodeFieldAt(off) +
                     "): " + what);
    };
    const std::uint32_t crc = Get<std::uint32_t>(p + kNCrc);
    if (dataset::Crc32c(p, kNCrc) != crc) {
      const std::int64_t e = dataset::LocateSingleByteError({p, kNCrc}, crc);
      const std::size_t off = e >= 0 ? static_cast<std::size_t>(e) : kNCrc;
      return bad(off,
                 e >= 0 ? "fails the record CRC32C (damaged byte)" : "fails the record CRC32C");
    }
    SeaNode& s = d.nodes_[static_cast<std::size_t>(k)];
    TreeNode& t = s.tree;
    t.parent = Get<std::int32_t>(p + kNParent);
    t.children = {Get<std::int32_t>(p + kNChild0), Get<std::int32_t>(p + kNChild1)};
    t.level = Get<std::uint16_t>(p + kNLevel);
    if (p[kNKind] > 2) return bad(kNKind, "expected 0..2");
    t.kind = static_cast<NodeKind>(p[kNKind]);
    if (p[kNFlags] != 0) return bad(kNFlags, "expected 0");
    t.image = Get<std::uint32_t>(p + kNImage);
    s.frame_number = Get<std::uint64_t>(p + kNFrame);
    t.image_node = Get<std::int32_t>(p + kNImageNode);
    s.blob = Get<std::int32_t>(p + kNBlob);
    t.position = {Get<double>(p + kNPosition), Get<double>(p + kNPosition + 8)};
    double pose[7];
    for (int i = 0; i < 7; ++i) pose[i] = Get<double>(p + kNPose + std::ptrdiff_t{8} * i);
    for (int i = 0; i < 7; ++i) {
      if (!std::isfinite(pose[i]))
        return bad(kNPose + 8 * static_cast<std::size_t>(i), "not finite");
    }
    const double qn =
        std::sqrt(pose[3] * pose[3] + pose[4] * pose[4] + pose[5] * pose[5] + pose[6] * pose[6]);
    if (std::abs(qn - 1) > 1e-6) return bad(kNPose + 24, "orientation is not a unit quaternion");
    s.T_world_camera = geom::SE3d(geom::SE3d::Quat(pose[3], pose[4], pose[5], pose[6]),
                                  geom::Vec3d(pose[0], pose[1], pose[2]));
    for (int i = 0; i < 6; ++i) {
      s.offset.v[static_cast<std::size_t>(i)] = Get<float>(p + kNOffset + std::ptrdiff_t{4} * i);
      if (!std::isfinite(s.offset.v[static_cast<std::size_t>(i)]))
        return bad(kNOffset + 4 * static_cast<std::size_t>(i), "not finite");
    }
    for (int i = 0; i < 4; ++i)
      t.bounds[static_cast<std::size_t>(i)] = Get<double>(p + kNBounds + std::ptrdiff_t{8} * i);
    if (!t.position.allFinite()) return bad(kNPosition, "not finite");
    if (!(t.bounds[0] <= t.position.x() && t.position.x() <= t.bounds[2] &&
          t.bounds[1] <= t.position.y() && t.position.y() <= t.bounds[3]))
      return bad(kNBounds, "bounds do not hold the node's viewpoint");
    auto in_range = [&](std::int32_t v) { return v == kNoNode || (v >= 0 && v < n); };
    if (!in_range(t.parent)) return bad(kNParent, "not a node: " + std::to_string(t.parent));
    if (!in_range(t.children[0])) return bad(kNChild0, "not a node");
    if (!in_range(t.children[1])) return bad(kNChild1, "not a node");
    if (t.image_node < 0 || t.image_node >= n) return bad(kNImageNode, "not a node");
    if (t.kind == NodeKind::kPlaceholder
            ? s.blob != kNoNode
            : (s.blob < 0 || s.blob >= static_cast<std::int32_t>(h.blob_count))) {
      return bad(kNBlob, std::string(NodeKindName(t.kind)) +
                             (t.kind == NodeKind::kPlaceholder ? " must have no blob (-1)"
                                                               : " needs a blob 0..blob_count-1"));
    }
    if (t.image >= h.node_count) return bad(kNImage, "image index beyond the node count");
  }
  // Structure: links both ways, levels, the root, kinds and where they point.
  std::vector<std::int32_t> blob_node(h.blob_count, kNoNode);
  std::uint32_t images = 0;
  for (std::int32_t k = 0; k < n; ++k) {
    const SeaNode& s = d.nodes_[static_cast<std::size_t>(k)];
    const TreeNode& t = s.tree;
    const std::size_t base = h.table_offset + static_cast<std::size_t>(k) * kSeaNodeRecordSize;
    auto bad = [&](std::size_t off, const std::string& what) {
      return Corrupt(source + ": node " + std::to_string(k) + " (file byte " +
                     std::to_string(base + off) + ", " + NodeFieldAt(off) + "): " + what);
    };
    if ((t.parent == kNoNode) != (k == h.root))
      return bad(kNParent, k == h.root ? "the root has a parent" : "no parent, but not the root");
    if (t.parent != kNoNode) {
      const TreeNode& p = d.nodes_[static_cast<std::size_t>(t.parent)].tree;
      if (p.children[0] != k && p.children[1] != k)
        return bad(kNParent, "parent " + std::to_string(t.parent) + " does not list it as a child");
      if (t.level != p.level + 1) return bad(kNLevel, "expected the parent's level + 1");
    } else if (t.level != 0) {
      return bad(kNLevel, "the root's level must be 0");
    }
    for (int c = 0; c < 2; ++c) {
      const std::int32_t ch = t.children[static_cast<std::size_t>(c)];
      if (ch != kNoNode && d.nodes_[static_cast<std::size_t>(ch)].tree.parent != k) {
        return bad(c == 0 ? kNChild0 : kNChild1,
                   "child " + std::to_string(ch) + " has another parent");
      }
    }
    if (t.children[0] != kNoNode && t.children[0] == t.children[1])
      return bad(kNChild1, "both children are one node");
    const SeaNode& in = d.nodes_[static_cast<std::size_t>(t.image_node)];
    switch (t.kind) {
      case NodeKind::kReference:
        if (t.image_node != k) return bad(kNImageNode, "a reference points at itself");
        break;
      case NodeKind::kResidual:
        if (in.tree.kind != NodeKind::kReference)
          return bad(kNImageNode, "a residual's source must be a reference");
        if (in.tree.level >= t.level)
          return bad(kNImageNode, "a residual's source must be above it");
        break;
      case NodeKind::kPlaceholder:
        if (in.tree.kind == NodeKind::kPlaceholder || in.tree.image != t.image)
          return bad(kNImageNode, "a placeholder must point at the stored node of its image");
        if (in.tree.level >= t.level)
          return bad(kNImageNode, "a placeholder must point up the tree");
        break;
    }
    if (s.blob != kNoNode) {
      if (blob_node[static_cast<std::size_t>(s.blob)] != kNoNode) {
        return bad(kNBlob, "blob " + std::to_string(s.blob) + " belongs to node " +
                               std::to_string(blob_node[static_cast<std::size_t>(s.blob)]) +
                               " too");
      }
      blob_node[static_cast<std::size_t>(s.blob)] = k;
      images = std::max(images, t.image + 1);
    }
  }
  // Levels link to the root, so with n - 1 parent links the graph is one tree (no cycles: a
  // cycle would need a level equal to itself plus its length).
  d.owners_.assign(images, kNoNode);
  for (std::int32_t k = 0; k < n; ++k) {
    const SeaNode& s = d.nodes_[static_cast<std::size_t>(k)];
    if (s.blob == kNoNode) continue;
    if (s.tree.image >= images || d.owners_[s.tree.image] != kNoNode) {
      return Corrupt(source + ": node " + std::to_string(k) + ": image " +
                     std::to_string(s.tree.image) + " is stored twice");
    }
    d.owners_[s.tree.image] = k;
  }
  for (std::uint32_t i = 0; i < images; ++i) {
    if (d.owners_[i] == kNoNode)
      return Corrupt(source + ": image " + std::to_string(i) + " is stored by no node");
  }
  d.blobs_.resize(h.blob_count);
  for (std::uint32_t b = 0; b < h.blob_count; ++b) {
    const std::size_t base = static_cast<std::size_t>(b) * kSeaIndexEntrySize;
    const std::uint8_t* p = index.data() + base;
    const std::string at = source + ": blob index entry " + std::to_string(b) + " (file byte " +
                           std::to_string(h.index_offset + base);
    if (dataset::Crc32c(p, 20) != Get<std::uint32_t>(p + 20)) {
      const std::int64_t e = dataset::LocateSingleByteError({p, 20}, Get<std::uint32_t>(p + 20));
      static const char* field[] = {"offset", "size", "crc32c", "node", "entry_crc"};
      const std::size_t off = e >= 0 && e < 20 ? static_cast<std::size_t>(e) : 20;
      return Corrupt(source + ": blob index entry " + std::to_string(b) + " (file byte " +
                     std::to_string(h.index_offset + base + off) + ", " +
                     field[off < 8    ? 0
                           : off < 12 ? 1
                           : off < 16 ? 2
                           : off < 20 ? 3
                                      : 4] +
                     "): fails the entry CRC32C");
    }
    BlobRef& r = d.blobs_[b];
    r.offset = Get<std::uint64_t>(p);
    r.size = Get<std::uint32_t>(p + 8);
    r.crc32c = Get<std::uint32_t>(p + 12);
    r.node = Get<std::int32_t>(p + 16);
    if (r.offset < h.blobs_offset || r.offset + r.size > h.table_offset ||
        r.offset + r.size < r.offset) {
      return Corrupt(at + ", offset): bytes " + std::to_string(r.offset) + ".." +
                     std::to_string(r.offset + r.size) + " are outside the blob region " +
                     std::to_string(h.blobs_offset) + ".." + std::to_string(h.table_offset));
    }
    if (r.node != blob_node[b]) {
      return Corrupt(at + ", node): says node " + std::to_string(r.node) + ", the table says " +
                     std::to_string(blob_node[b]));
    }
  }
  if (meta.size() != h.metadata_size + 4) {
    return Corrupt(source + ": metadata is " + std::to_string(meta.size()) + " bytes, expected " +
                   std::to_string(h.metadata_size + 4));
  }
  if (dataset::Crc32c(meta.data(), h.metadata_size) !=
      Get<std::uint32_t>(meta.data() + h.metadata_size)) {
    return Corrupt(source + ": metadata (file bytes " + std::to_string(h.metadata_offset) + ".." +
                   std::to_string(h.metadata_offset + h.metadata_size) + ") fails its CRC32C");
  }
  d.metadata_ = nlohmann::json::parse(
      meta.begin(), meta.begin() + static_cast<std::ptrdiff_t>(h.metadata_size), nullptr, false);
  if (d.metadata_.is_discarded() || !d.metadata_.is_object())
    return Corrupt(source + ": metadata is not a JSON object");
  if (d.metadata_.value("format", "") != "soi-sea")
    return Corrupt(source + ": metadata: format is not \"soi-sea\"");
  return d;
}

Result<SeaDirectory> SeaDirectory::ParseFile(std::span<const std::uint8_t> file,
                                             const std::string& source) {
  SOI_ASSIGN_OR_RETURN(SeaHeader h, ParseHeader(file, source));
  if (file.size() < h.file_size()) {
    return Corrupt(source + ": truncated: " + std::to_string(file.size()) +
                   " bytes, the header says " + std::to_string(h.file_size()) +
                   (file.size() < h.table_offset      ? " (cut inside the blobs)"
                    : file.size() < h.index_offset    ? " (cut inside the node table)"
                    : file.size() < h.metadata_offset ? " (cut inside the blob index)"
                                                      : " (cut inside the metadata)"));
  }
  if (file.size() > h.file_size()) {
    return Corrupt(source + ": " + std::to_string(file.size() - h.file_size()) +
                   " bytes after the end the header gives (" + std::to_string(h.file_size()) + ")");
  }
  return Parse(h, file.subspan(h.table_offset, h.index_offset - h.table_offset),
               file.subspan(h.index_offset, h.metadata_offset - h.index_offset),
               file.subspan(h.metadata_offset, h.metadata_size + 4), source);
}

Result<std::filesystem::path> SceneFile(const SeaDirectory& dir,
                                        const std::filesystem::path& sea_path) {
  const nlohmann::json& m = dir.metadata();
  const nlohmann::json* src = m.is_object() && m.contains("source") ? &m["source"] : nullptr;
  if (src == nullptr || !src->is_object() || !src->contains("scene_file") ||
      !(*src)["scene_file"].is_string() || (*src)["scene_file"].get<std::string>().empty()) {
    return NotFound(dir.source() +
                    ": metadata source.scene_file: none (a container compressed without a "
                    "scene); name the scene with --scene");
  }
  const std::filesystem::path named = (*src)["scene_file"].get<std::string>();
  std::error_code ec;
  if (std::filesystem::exists(named, ec) || named.is_absolute()) return named;
  const std::filesystem::path beside = sea_path.parent_path() / named;
  if (std::filesystem::exists(beside, ec)) return beside;
  return named;
}

// ---------------------------------------------------------------- SeaFile

namespace {
Status WriteAll(int fd, const std::uint8_t* p, std::size_t n, const std::string& what) {
  while (n > 0) {
    const ssize_t r = ::write(fd, p, n);
    if (r < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus("writing " + what, errno);
    }
    p += r;
    n -= static_cast<std::size_t>(r);
  }
  return Status::Ok();
}
}  // namespace

Result<std::unique_ptr<SeaFile>> SeaFile::Open(const std::filesystem::path& path) {
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<ByteSource> source, OpenFileSource(path));
  return Open(std::shared_ptr<ByteSource>(std::move(source)));
}

Result<std::unique_ptr<SeaFile>> SeaFile::Open(std::shared_ptr<ByteSource> source) {
  if (!source) return InvalidArgument("sea file: no byte source");
  const std::string src = source->name();
  std::unique_ptr<SeaFile> f(new SeaFile());
  f->source_ = std::move(source);
  const std::uint64_t size = f->source_->size();
  SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> head,
                       f->source_->Read(0, std::min<std::uint64_t>(size, kSeaHeaderSize)));
  SOI_ASSIGN_OR_RETURN(SeaHeader h, ParseHeader(head, src));
  if (size != h.file_size()) {
    if (size < h.file_size()) {
      return Corrupt(src + ": truncated: " + std::to_string(size) + " bytes, the header says " +
                     std::to_string(h.file_size()) +
                     (size < h.table_offset      ? " (cut inside the blobs)"
                      : size < h.index_offset    ? " (cut inside the node table)"
                      : size < h.metadata_offset ? " (cut inside the blob index)"
                                                 : " (cut inside the metadata)"));
    }
    return Corrupt(src + ": " + std::to_string(size - h.file_size()) +
                   " bytes after the end the header gives (" + std::to_string(h.file_size()) + ")");
  }
  // The directory is one contiguous tail: one read (one request over HTTP).
  SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> dir,
                       f->source_->Read(h.table_offset, h.file_size() - h.table_offset));
  const std::span<const std::uint8_t> all(dir);
  const std::size_t t = h.index_offset - h.table_offset, i = h.metadata_offset - h.index_offset;
  SOI_ASSIGN_OR_RETURN(f->dir_, SeaDirectory::Parse(h, all.subspan(0, t), all.subspan(t, i),
                                                    all.subspan(t + i), src));
  return f;
}

Result<std::vector<std::uint8_t>> SeaFile::ReadBlob(std::int32_t blob) const {
  if (blob < 0 || static_cast<std::size_t>(blob) >= dir_.blobs().size())
    return InvalidArgument(dir_.source() + ": no blob " + std::to_string(blob));
  const BlobRef& r = dir_.blobs()[static_cast<std::size_t>(blob)];
  SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> out, source_->Read(r.offset, r.size));
  SOI_RETURN_IF_ERROR(dir_.CheckBlob(blob, out));
  return out;
}

// ---------------------------------------------------------------- SeaWriter

SeaWriter::~SeaWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
}

Result<std::unique_ptr<SeaWriter>> SeaWriter::Create(const std::filesystem::path& path) {
  std::unique_ptr<SeaWriter> w(new SeaWriter());
  w->path_ = path;
  w->tmp_ = path;
  w->tmp_ += ".partial";
  w->fd_ = ::open(w->tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (w->fd_ < 0) return ErrnoStatus("creating " + w->tmp_.string(), errno);
  const std::array<std::uint8_t, kSeaHeaderSize> zero{};
  SOI_RETURN_IF_ERROR(WriteAll(w->fd_, zero.data(), zero.size(), w->tmp_.string()));
  return w;
}

Result<std::int32_t> SeaWriter::AddBlob(std::int32_t node, std::span<const std::uint8_t> bytes) {
  if (fd_ < 0) return FailedPrecondition("sea writer: finished");
  if (bytes.size() > 0xffffffffu) return InvalidArgument("sea writer: blob over 4 GiB");
  SOI_RETURN_IF_ERROR(WriteAll(fd_, bytes.data(), bytes.size(), tmp_.string()));
  blobs_.push_back(
      {offset_, static_cast<std::uint32_t>(bytes.size()), dataset::Crc32c(bytes), node});
  offset_ += bytes.size();
  return static_cast<std::int32_t>(blobs_.size() - 1);
}

Status SeaWriter::Finish(SeaHeader h, const std::vector<SeaNode>& nodes,
                         const nlohmann::json& metadata) {
  if (fd_ < 0) return FailedPrecondition("sea writer: finished");
  h.format_version = kSeaFormatVersion;
  h.node_count = static_cast<std::uint32_t>(nodes.size());
  h.blob_count = static_cast<std::uint32_t>(blobs_.size());
  h.blobs_offset = kSeaHeaderSize;
  h.blobs_size = offset_ - kSeaHeaderSize;
  h.table_offset = offset_;
  h.index_offset = h.table_offset + nodes.size() * kSeaNodeRecordSize;
  h.metadata_offset = h.index_offset + blobs_.size() * kSeaIndexEntrySize;
  std::vector<std::uint8_t> out(nodes.size() * kSeaNodeRecordSize +
                                blobs_.size() * kSeaIndexEntrySize);
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    std::uint8_t* p = out.data() + k * kSeaNodeRecordSize;
    const SeaNode& s = nodes[k];
    const TreeNode& t = s.tree;
    Put<std::int32_t>(p + kNParent, t.parent);
    Put<std::int32_t>(p + kNChild0, t.children[0]);
    Put<std::int32_t>(p + kNChild1, t.children[1]);
    Put<std::uint16_t>(p + kNLevel, t.level);
    p[kNKind] = static_cast<std::uint8_t>(t.kind);
    p[kNFlags] = 0;
    Put<std::uint32_t>(p + kNImage, t.image);
    Put<std::uint64_t>(p + kNFrame, s.frame_number);
    Put<std::int32_t>(p + kNImageNode, t.image_node);
    Put<std::int32_t>(p + kNBlob, s.blob);
    Put<double>(p + kNPosition, t.position.x());
    Put<double>(p + kNPosition + 8, t.position.y());
    const auto& q = s.T_world_camera.rotation();
    const auto& tr = s.T_world_camera.translation();
    const double pose[7] = {tr.x(), tr.y(), tr.z(), q.w(), q.x(), q.y(), q.z()};
    for (int i = 0; i < 7; ++i) Put<double>(p + kNPose + std::ptrdiff_t{8} * i, pose[i]);
    for (int i = 0; i < 6; ++i)
      Put<float>(p + kNOffset + std::ptrdiff_t{4} * i, s.offset.v[static_cast<std::size_t>(i)]);
    for (int i = 0; i < 4; ++i)
      Put<double>(p + kNBounds + std::ptrdiff_t{8} * i, t.bounds[static_cast<std::size_t>(i)]);
    Put<std::uint32_t>(p + kNCrc, dataset::Crc32c(p, kNCrc));
  }
  for (std::size_t b = 0; b < blobs_.size(); ++b) {
    std::uint8_t* p = out.data() + nodes.size() * kSeaNodeRecordSize + b * kSeaIndexEntrySize;
    Put<std::uint64_t>(p, blobs_[b].offset);
    Put<std::uint32_t>(p + 8, blobs_[b].size);
    Put<std::uint32_t>(p + 12, blobs_[b].crc32c);
    Put<std::int32_t>(p + 16, blobs_[b].node);
    Put<std::uint32_t>(p + 20, dataset::Crc32c(p, 20));
  }
  const std::string js = metadata.dump();
  h.metadata_size = js.size();
  out.insert(out.end(), js.begin(), js.end());
  std::uint8_t crc[4];
  Put<std::uint32_t>(crc, dataset::Crc32c(js.data(), js.size()));
  out.insert(out.end(), crc, crc + 4);
  SOI_RETURN_IF_ERROR(WriteAll(fd_, out.data(), out.size(), tmp_.string()));
  const auto head = EncodeHeader(h);
  if (::pwrite(fd_, head.data(), head.size(), 0) != static_cast<ssize_t>(head.size()))
    return ErrnoStatus("writing the header of " + tmp_.string(), errno);
  if (::fsync(fd_) != 0) return ErrnoStatus("fsync " + tmp_.string(), errno);
  ::close(fd_);
  fd_ = -1;
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec)
    return IoError("renaming " + tmp_.string() + " to " + path_.string() + ": " + ec.message());
  return Status::Ok();
}

}  // namespace soi::sea
