// The index record: one per captured frame, binary, little-endian, versioned, with magic, length
// and CRC32C framing so a reader can resynchronise after damage. docs/dataset-format.md gives the
// layout byte by byte; the constants below are that layout. Value types and pure functions;
// thread-safe.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::dataset {

// One fiducial (e.g. AprilTag) detection in a frame, in pixels of that frame.
struct FiducialDetection {
  uint16_t family_id = 0;  // index into the metadata's fiducial family list
  uint32_t tag_id = 0;
  std::array<float, 8> corners{};  // x0, y0, ... x3, y3 in the detector's corner order
  std::array<float, 2> centre{};
  float decision_margin = 0.0f;

  bool operator==(const FiducialDetection&) const = default;
};

// Frame flags (bit values of FrameRecord::flags). Unknown bits are kept as read.
enum FrameFlags : uint32_t {
  kFlagFewFiducials = 1u << 0,        // fewer fiducials than the tracker needs for a full fix
  kFlagOdometryOnly = 1u << 1,        // live pose comes from wheel odometry alone
  kFlagDroppedPredecessor = 1u << 2,  // one or more frames before this one were dropped
  kFlagPoseInvalid = 1u << 3,         // no usable live pose; pose fields are placeholders
};

struct FrameRecord {
  uint64_t frame_number = 0;
  int64_t capture_time_ns = 0;  // capture clock, nanoseconds
  uint32_t exposure_us = 0;
  float gain = 0.0f;  // sensor analogue gain, linear
  uint32_t flags = 0;
  // Where the JPEG bytes are; filled in by DatasetWriter::Append.
  uint32_t segment_id = 0;
  uint64_t segment_offset = 0;
  uint32_t frame_length = 0;
  uint32_t frame_crc32c = 0;
  // Wheel odometry: raw encoder counts and the integrated planar pose (m, m, rad).
  int64_t encoder_left = 0;
  int64_t encoder_right = 0;
  double odom_x = 0.0, odom_y = 0.0, odom_theta = 0.0;
  // Live pose T_world_camera: position (m) and unit quaternion (w, x, y, z).
  std::array<double, 3> position{};
  std::array<double, 4> orientation{1.0, 0.0, 0.0, 0.0};
  // 6x6 covariance, row-major, of (x, y, z, rx, ry, rz) with (rx, ry, rz) a rotation-vector
  // perturbation in the camera frame.
  std::array<double, 36> covariance{};
  std::vector<FiducialDetection> detections;

  bool operator==(const FrameRecord&) const = default;
};

// Layout constants (docs/dataset-format.md).
inline constexpr std::array<uint8_t, 8> kIndexFileMagic = {'S', 'O', 'I', 'I', 'N', 'D', 'E', 'X'};
// Version 2 adds commit records; version 1 files are still read (and appended to as version 1).
inline constexpr uint32_t kIndexFileVersion = 2;
inline constexpr uint32_t kOldestIndexFileVersion = 1;
inline constexpr size_t kIndexFileHeaderSize = 16;
inline constexpr uint32_t kRecordMagic = 0x52494F53;  // bytes 'S' 'O' 'I' 'R'
inline constexpr uint16_t kRecordVersion = 1;
inline constexpr size_t kRecordHeaderSize = 16;
inline constexpr size_t kRecordTrailerSize = 4;
inline constexpr size_t kFixedPayloadSize = 440;
inline constexpr size_t kDetectionSize = 52;
inline constexpr size_t kMaxDetections = 1024;
inline constexpr size_t kMaxPayloadSize = kFixedPayloadSize + kMaxDetections * kDetectionSize;
// A commit record (index version 2) follows the frame records of each commit: it says the
// frames before it were made durable, so that damage after the last one is known to be the
// uncommitted tail of a power cut, whatever survived beyond it.
inline constexpr uint32_t kCommitMagic = 0x43494F53;  // bytes 'S' 'O' 'I' 'C'
inline constexpr uint16_t kCommitVersion = 1;
inline constexpr size_t kCommitPayloadSize = 16;
inline constexpr size_t kCommitRecordSize =
    kRecordHeaderSize + kCommitPayloadSize + kRecordTrailerSize;

// Bytes of the index file header.
std::array<uint8_t, kIndexFileHeaderSize> EncodeIndexFileHeader(
    uint32_t version = kIndexFileVersion);
// Checks an index file header and returns its format version; names the byte and what was
// expected.
Result<uint32_t> CheckIndexFileHeader(std::span<const uint8_t> bytes);

// Appends a commit record: `frames_committed` frame records in the index up to it, of which
// `records_in_block` since the previous commit record (or the file header).
void EncodeCommitRecord(uint64_t frames_committed, uint32_t records_in_block,
                        std::vector<uint8_t>& out);

// Appends the framed record (header, payload, CRC) to `out`. InvalidArgument if it has more than
// kMaxDetections detections.
Status EncodeRecord(const FrameRecord& record, std::vector<uint8_t>& out);
// Size of the framed record for `record`.
size_t EncodedRecordSize(const FrameRecord& record);
// Decodes one payload whose CRC has been checked; ParseError names the field on inconsistency.
Result<FrameRecord> DecodePayload(std::span<const uint8_t> payload);

// Name of the field at `offset` within a framed record of `record_size` bytes, e.g.
// "payload_length", "covariance[7]", "detections[2].corners[5]", "record_crc".
std::string FieldAtRecordOffset(size_t offset, size_t record_size);

// What parsing an index found besides good records.
enum class IssueKind {
  kCorruptRecord,  // a record whose header or record CRC fails, or that does not decode
  kTornTail,       // the index (or the frames it references) ends part-way through a record;
                   // damaged records with no good record after them count as torn tail
  kMissingFrame,   // a record in the middle whose frame bytes are not in their segment
  kCorruptFrame,   // a frame whose bytes fail their CRC32C
};
const char* IssueKindName(IssueKind kind);

struct Issue {
  IssueKind kind = IssueKind::kCorruptRecord;
  uint64_t record_number = 0;  // ordinal of the record in the index, counting damaged ones
  uint64_t record_offset = 0;  // where the damaged record (or skipped span) starts in the index
  uint64_t byte_offset = 0;    // the damaged byte when located, else record_offset; for
                               // kCorruptFrame and kMissingFrame, the frame's segment offset
  uint64_t byte_length = 0;    // bytes the issue covers from byte_offset
  std::string field;           // the damaged field when it can be named, else empty
  std::string message;         // a full sentence for people
};

struct IndexEntry {
  FrameRecord record;
  uint64_t record_number = 0;  // ordinal in the index, counting damaged records
  uint64_t index_offset = 0;   // byte offset of the record in the index file
  uint32_t record_size = 0;    // framed size in bytes
};

struct IndexScan {
  std::vector<IndexEntry> entries;  // the good records, in file order
  std::vector<Issue> issues;
  uint64_t index_size = 0;
  // Where the torn tail starts (== index_size when there is none): trimming the index here
  // leaves only whole records.
  uint64_t torn_tail_offset = 0;
  uint64_t records_seen = 0;  // good plus damaged records
  uint32_t index_version = 0;
  // Version 2: where the last commit record that vouches for its block ends (intact, no damage
  // since the previous commit record, its record count right); the file header's end when
  // there is none. Damage at or after it is the uncommitted tail. 0 for version 1.
  uint64_t committed_end = 0;
  bool has_torn_tail() const { return torn_tail_offset < index_size; }
};

// Parses a whole index file image. Fails only when the file header is bad; damage after it is
// reported in IndexScan::issues and the parser resynchronises on the next valid record header.
// Lengths are validated before use, so memory stays bounded by the input size.
Result<IndexScan> ParseIndex(std::span<const uint8_t> bytes);

}  // namespace soi::dataset
