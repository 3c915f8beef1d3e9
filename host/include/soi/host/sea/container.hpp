// The sea-of-images container: one file holding the multiresolution tree, its image blobs and an
// index for random access (docs/compression.md gives the layout byte by byte).
//
//   header (96 bytes, CRC32C) | blobs ... | node table (168 bytes a node, CRC32C each) |
//   blob index (24 bytes a blob, CRC32C each) | metadata JSON + CRC32C
//
// Little-endian. A reader validates everything before use and names the region, node, blob and
// byte of any problem; a flipped byte or a truncated file is an error, never a crash.
//
// The split between directory (header, table, index, metadata: small, read once) and blobs (read
// by node, through whatever reader the caller likes) is what a prefetcher needs: SeaDirectory
// gives the tree links, subtree bounds and blob offsets; the decoder works on blob bytes the
// caller has read.
//
// SeaDirectory and SeaFile are immutable after Open/Parse; their const members are thread-safe
// (SeaFile reads with pread). SeaWriter is bound to one thread.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/host/sea/byte_source.hpp"
#include "soi/host/sea/codec.hpp"
#include "soi/host/sea/predictor.hpp"
#include "soi/host/sea/tree.hpp"

namespace soi::sea {

inline constexpr std::array<std::uint8_t, 8> kSeaMagic = {'S', 'O', 'I', '-', 'S', 'E', 'A', 0};
inline constexpr std::uint32_t kSeaFormatVersion = 1;
inline constexpr std::size_t kSeaHeaderSize = 96;
inline constexpr std::size_t kSeaNodeRecordSize = 168;
inline constexpr std::size_t kSeaIndexEntrySize = 24;
inline constexpr std::uint32_t kSeaMaxNodes = 1u << 24;
inline constexpr std::uint64_t kSeaMaxMetadataBytes = 64u << 20;

struct SeaHeader {
  std::uint32_t format_version = kSeaFormatVersion;
  std::uint32_t node_count = 0;
  std::uint32_t blob_count = 0;
  Codec codec = Codec::kJpeg;
  PredictorKind predictor = PredictorKind::kDifferencing;
  std::uint16_t levels_per_reference = 5;
  std::uint32_t width = 0, height = 0;
  std::int32_t root = kNoNode;
  std::uint64_t blobs_offset = kSeaHeaderSize, blobs_size = 0;
  std::uint64_t table_offset = 0, index_offset = 0, metadata_offset = 0, metadata_size = 0;
  // The file size the header implies.
  std::uint64_t file_size() const { return metadata_offset + metadata_size + 4; }
};

// A node as stored: the tree node plus what decoding and prefetching need.
struct SeaNode {
  TreeNode tree;
  std::uint64_t frame_number = 0;  // the dataset frame of tree.image
  std::int32_t blob = kNoNode;     // index into the blob index; kNoNode for a placeholder
  geom::SE3d T_world_camera;       // pose of the viewpoint's camera
  ProxyOffset offset;              // residuals: the proxy registration offsets used
};

struct BlobRef {
  std::uint64_t offset = 0;  // absolute, in the file
  std::uint32_t size = 0;
  std::uint32_t crc32c = 0;
  std::int32_t node = kNoNode;
};

// Encodes / parses the header; the parser names the field and byte that is wrong.
std::array<std::uint8_t, kSeaHeaderSize> EncodeHeader(const SeaHeader& h);
Result<SeaHeader> ParseHeader(std::span<const std::uint8_t> bytes, const std::string& source);
// Name of the field at `offset` in a node record ("parent", "pose.qw", "record_crc", ...).
std::string NodeFieldAt(std::size_t offset);

class SeaDirectory {
 public:
  // Parses and validates the table, index and metadata regions against the header; `source`
  // names the file in messages. Structure is checked too: links, levels, kinds, blob ownership.
  static Result<SeaDirectory> Parse(const SeaHeader& header, std::span<const std::uint8_t> table,
                                    std::span<const std::uint8_t> index,
                                    std::span<const std::uint8_t> metadata,
                                    const std::string& source);
  // The whole file in memory (tests, fuzzing): header, then the regions it points to.
  static Result<SeaDirectory> ParseFile(std::span<const std::uint8_t> file,
                                        const std::string& source);

  const SeaHeader& header() const { return header_; }
  const std::vector<SeaNode>& nodes() const { return nodes_; }
  const SeaNode& node(std::int32_t k) const { return nodes_.at(static_cast<std::size_t>(k)); }
  const std::vector<BlobRef>& blobs() const { return blobs_; }
  const nlohmann::json& metadata() const { return metadata_; }
  const std::string& source() const { return source_; }
  // The node storing captured image `image` (input index), or kNoNode.
  std::int32_t OwnerOfImage(std::uint32_t image) const;
  std::size_t image_count() const { return owners_.size(); }
  // Checks a blob's bytes against the index (size and CRC32C), naming node and file bytes.
  Status CheckBlob(std::int32_t blob, std::span<const std::uint8_t> bytes) const;

 private:
  SeaHeader header_;
  std::vector<SeaNode> nodes_;
  std::vector<BlobRef> blobs_;
  std::vector<std::int32_t> owners_;
  nlohmann::json metadata_;
  std::string source_;
};

// The scene a container was compressed with: its metadata's source.scene_file as `soi compress`
// wrote it (absolute, or relative to where it ran: tried as is, then beside `sea_path`; the name
// as written when neither exists). NotFound naming the file and field when the metadata has
// none (or not a string).
Result<std::filesystem::path> SceneFile(const SeaDirectory& directory,
                                        const std::filesystem::path& sea_path);

// Reads blobs of one container through a byte source (a file's pread, or HTTP ranges through
// host/serve). Open validates header and directory, reading the header and then the directory
// (table, index, metadata: the file's contiguous tail) in one read each.
class SeaFile {
 public:
  static Result<std::unique_ptr<SeaFile>> Open(const std::filesystem::path& path);
  static Result<std::unique_ptr<SeaFile>> Open(std::shared_ptr<ByteSource> source);
  ~SeaFile() = default;
  SeaFile(const SeaFile&) = delete;
  SeaFile& operator=(const SeaFile&) = delete;
  const SeaDirectory& directory() const { return dir_; }
  // The source it reads (shared: a prefetcher reads the blobs through the same one).
  const std::shared_ptr<ByteSource>& source() const { return source_; }
  // Blob `blob`'s bytes, checked against its CRC32C.
  Result<std::vector<std::uint8_t>> ReadBlob(std::int32_t blob) const;

 private:
  SeaFile() = default;
  std::shared_ptr<ByteSource> source_;
  SeaDirectory dir_;
};

// Writes a container: blobs as they come, then the directory, then the header (the file appears
// under its name, atomically, only when Finish succeeds).
class SeaWriter {
 public:
  static Result<std::unique_ptr<SeaWriter>> Create(const std::filesystem::path& path);
  ~SeaWriter();
  SeaWriter(const SeaWriter&) = delete;
  SeaWriter& operator=(const SeaWriter&) = delete;
  // Appends the blob of `node`; returns its blob index.
  Result<std::int32_t> AddBlob(std::int32_t node, std::span<const std::uint8_t> bytes);
  // Writes table, index, metadata and header. `nodes[k].blob` must name blobs added here.
  Status Finish(SeaHeader header, const std::vector<SeaNode>& nodes,
                const nlohmann::json& metadata);
  std::uint64_t bytes_written() const { return offset_; }

 private:
  SeaWriter() = default;
  std::filesystem::path path_, tmp_;
  int fd_ = -1;
  std::uint64_t offset_ = kSeaHeaderSize;
  std::vector<BlobRef> blobs_;
};

}  // namespace soi::sea
