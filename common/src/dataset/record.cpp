#include "soi/common/dataset/record.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <string_view>

#include "soi/common/dataset/crc32c.hpp"

namespace soi::dataset {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the index codec copies little-endian scalars directly");

// Field offsets within the payload (docs/dataset-format.md, "Record payload").
constexpr size_t kOffFrameNumber = 0;
constexpr size_t kOffCaptureTime = 8;
constexpr size_t kOffExposure = 16;
constexpr size_t kOffGain = 20;
constexpr size_t kOffFlags = 24;
constexpr size_t kOffSegmentId = 28;
constexpr size_t kOffSegmentOffset = 32;
constexpr size_t kOffFrameLength = 40;
constexpr size_t kOffFrameCrc = 44;
constexpr size_t kOffEncoderLeft = 48;
constexpr size_t kOffEncoderRight = 56;
constexpr size_t kOffOdomX = 64;
constexpr size_t kOffOdomY = 72;
constexpr size_t kOffOdomTheta = 80;
constexpr size_t kOffPosition = 88;
constexpr size_t kOffOrientation = 112;
constexpr size_t kOffCovariance = 144;
constexpr size_t kOffDetectionCount = 432;
constexpr size_t kOffReserved16 = 434;
constexpr size_t kOffReserved32 = 436;
static_assert(kOffReserved32 + 4 == kFixedPayloadSize);

// Within one detection.
constexpr size_t kDetFamily = 0;
constexpr size_t kDetReserved = 2;
constexpr size_t kDetTagId = 4;
constexpr size_t kDetCorners = 8;
constexpr size_t kDetCentre = 40;
constexpr size_t kDetMargin = 48;
static_assert(kDetMargin + 4 == kDetectionSize);

// Record header.
constexpr size_t kHdrMagic = 0;
constexpr size_t kHdrVersion = 4;
constexpr size_t kHdrFlags = 6;
constexpr size_t kHdrLength = 8;
constexpr size_t kHdrCrc = 12;
// Bytes of a record header the header CRC covers.
constexpr size_t kHeaderCovered = 12;
// Single-byte damage is located only in records up to this size, to bound the work per record.
constexpr size_t kMaxLocateSize = 4096;

template <typename T>
void Put(uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}
template <typename T>
T Get(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

struct Header {
  uint32_t magic;
  uint16_t version;
  uint16_t flags;
  uint32_t payload_length;
  uint32_t header_crc;
};

Header ReadHeader(const uint8_t* p) {
  return {Get<uint32_t>(p + kHdrMagic), Get<uint16_t>(p + kHdrVersion),
          Get<uint16_t>(p + kHdrFlags), Get<uint32_t>(p + kHdrLength), Get<uint32_t>(p + kHdrCrc)};
}

// Writes a record header (frame or commit) at `h`, its CRC included.
void PutHeader(uint8_t* h, uint32_t magic, uint16_t version, size_t payload_length) {
  Put<uint32_t>(h + kHdrMagic, magic);
  Put<uint16_t>(h + kHdrVersion, version);
  Put<uint16_t>(h + kHdrFlags, 0);
  Put<uint32_t>(h + kHdrLength, static_cast<uint32_t>(payload_length));
  Put<uint32_t>(h + kHdrCrc, Crc32c(h, kHeaderCovered));
}

// A header that can be trusted: magic, CRC and a length within bounds.
bool HeaderValid(const Header& h, const uint8_t* p) {
  const bool frame = h.magic == kRecordMagic && h.payload_length >= kFixedPayloadSize &&
                     h.payload_length <= kMaxPayloadSize;
  const bool commit = h.magic == kCommitMagic && h.payload_length == kCommitPayloadSize;
  return (frame || commit) && h.header_crc == Crc32c(p, kHeaderCovered);
}

// Offset of the next position at or after `from` where a valid header starts, or npos.
size_t FindNextHeader(std::span<const uint8_t> bytes, size_t from) {
  const uint8_t* base = bytes.data();
  const size_t n = bytes.size();
  size_t pos = from;
  while (pos + kRecordHeaderSize <= n) {
    const void* hit = std::memchr(base + pos, 'S', n - kRecordHeaderSize + 1 - pos);
    if (hit == nullptr) break;
    pos = static_cast<size_t>(static_cast<const uint8_t*>(hit) - base);
    if (HeaderValid(ReadHeader(base + pos), base + pos)) return pos;
    ++pos;
  }
  return std::string_view::npos;
}

std::string Indexed(const char* name, size_t i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}

std::string PayloadField(size_t off) {
  struct Span {
    size_t begin, size, elem;
    const char* name;
  };
  static constexpr Span kFields[] = {
      {kOffFrameNumber, 8, 8, "frame_number"},
      {kOffCaptureTime, 8, 8, "capture_time_ns"},
      {kOffExposure, 4, 4, "exposure_us"},
      {kOffGain, 4, 4, "gain"},
      {kOffFlags, 4, 4, "flags"},
      {kOffSegmentId, 4, 4, "segment_id"},
      {kOffSegmentOffset, 8, 8, "segment_offset"},
      {kOffFrameLength, 4, 4, "frame_length"},
      {kOffFrameCrc, 4, 4, "frame_crc32c"},
      {kOffEncoderLeft, 8, 8, "encoder_left"},
      {kOffEncoderRight, 8, 8, "encoder_right"},
      {kOffOdomX, 8, 8, "odom_x"},
      {kOffOdomY, 8, 8, "odom_y"},
      {kOffOdomTheta, 8, 8, "odom_theta"},
      {kOffPosition, 24, 8, "position"},
      {kOffOrientation, 32, 8, "orientation"},
      {kOffCovariance, 288, 8, "covariance"},
      {kOffDetectionCount, 2, 2, "detection_count"},
      {kOffReserved16, 2, 2, "reserved"},
      {kOffReserved32, 4, 4, "reserved"},
  };
  if (off < kFixedPayloadSize) {
    for (const Span& f : kFields) {
      if (off >= f.begin && off < f.begin + f.size) {
        if (f.size == f.elem) return f.name;
        return Indexed(f.name, (off - f.begin) / f.elem);
      }
    }
  }
  const size_t rel = off - kFixedPayloadSize;
  const std::string det = Indexed("detections", rel / kDetectionSize);
  const size_t d = rel % kDetectionSize;
  if (d < kDetReserved) return det + ".family_id";
  if (d < kDetTagId) return det + ".reserved";
  if (d < kDetCorners) return det + ".tag_id";
  if (d < kDetCentre) return det + "." + Indexed("corners", (d - kDetCorners) / 4);
  if (d < kDetMargin) return det + "." + Indexed("centre", (d - kDetCentre) / 4);
  return det + ".decision_margin";
}

// Names the damaged field of a block that fails its CRC, when one byte explains it.
std::string LocateField(std::span<const uint8_t> covered, uint32_t stored, size_t record_size,
                        size_t covered_base, uint64_t* damaged_offset) {
  if (covered.size() > kMaxLocateSize) return {};
  const int64_t at = LocateSingleByteError(covered, stored);
  if (at < 0) return {};
  // Past the covered bytes means the stored CRC itself, which follows them directly.
  const size_t rec_off = covered_base + static_cast<size_t>(at);
  *damaged_offset = rec_off;
  return FieldAtRecordOffset(rec_off, record_size);
}

// Ends the scan's good part at `first`: one torn-tail issue (record `number`, `why`) to the end.
void PushTornTail(IndexScan& scan, uint64_t first, uint64_t number, const std::string& why) {
  Issue is;
  is.kind = IssueKind::kTornTail;
  is.record_number = number;
  is.record_offset = first;
  is.byte_offset = first;
  is.byte_length = scan.index_size - first;
  is.message = "torn tail at byte " + std::to_string(first) + " of the index, record " +
               std::to_string(number) + ": " + why + "; " + std::to_string(is.byte_length) +
               " bytes to trim";
  scan.issues.push_back(std::move(is));
  scan.torn_tail_offset = first;
}

// A power cut can persist part of the last records (a valid header, garbage after it), so
// damaged records that no good record follows are part of the torn tail: nothing committed can
// be among them, since a commit makes every record before it durable.
void TrailingDamageIsTorn(IndexScan& scan) {
  const uint64_t good_end =
      scan.entries.empty() ? kIndexFileHeaderSize
                           : scan.entries.back().index_offset + scan.entries.back().record_size;
  uint64_t first = scan.torn_tail_offset;
  size_t end = scan.issues.size();
  if (end > 0 && scan.issues[end - 1].kind == IssueKind::kTornTail) --end;
  size_t keep = end;
  while (keep > 0 && scan.issues[keep - 1].kind == IssueKind::kCorruptRecord &&
         scan.issues[keep - 1].record_offset >= good_end) {
    first = scan.issues[keep - 1].record_offset;
    --keep;
  }
  if (keep == end) return;
  std::string detail;
  for (size_t i = keep; i < scan.issues.size(); ++i) {
    detail += " [" + scan.issues[i].message + "]";
  }
  const uint64_t number = scan.issues[keep].record_number;
  scan.issues.resize(keep);
  PushTornTail(scan, first, number, "damaged records with no good record after them;" + detail);
}

// Version 2: the first damage at or after the last vouching commit record starts the torn tail,
// and everything after it goes with it, intact records too (they were never committed: a power
// cut persists pages in any order, so some may survive beyond a torn one).
void UncommittedDamageIsTorn(IndexScan& scan) {
  uint64_t first = scan.index_size;
  for (const Issue& is : scan.issues) {
    if (is.record_offset >= scan.committed_end) first = std::min(first, is.record_offset);
  }
  if (first >= scan.index_size) return;
  std::string detail;
  uint64_t number = scan.records_seen;
  for (const Issue& is : scan.issues) {
    if (is.record_offset < first) continue;
    number = std::min(number, is.record_number);
    detail += " [" + is.message + "]";
  }
  std::erase_if(scan.issues, [first](const Issue& is) { return is.record_offset >= first; });
  const auto intact = static_cast<size_t>(
      std::count_if(scan.entries.begin(), scan.entries.end(),
                    [first](const IndexEntry& e) { return e.index_offset >= first; }));
  scan.entries.resize(scan.entries.size() - intact);
  std::string why = "damage after the last commit (which ends at byte " +
                    std::to_string(scan.committed_end) + ");" + detail;
  if (intact > 0) {
    why += "; " + std::to_string(intact) +
           " intact records after the damage were never committed and go with it";
  }
  PushTornTail(scan, first, number, why);
}

void FinishTail(IndexScan& scan) {
  if (scan.index_version >= 2) {
    UncommittedDamageIsTorn(scan);
  } else {
    TrailingDamageIsTorn(scan);
  }
}

}  // namespace

const char* IssueKindName(IssueKind kind) {
  switch (kind) {
    case IssueKind::kCorruptRecord: return "corrupt record";
    case IssueKind::kTornTail: return "torn tail";
    case IssueKind::kMissingFrame: return "missing frame bytes";
    case IssueKind::kCorruptFrame: return "corrupt frame";
  }
  return "unknown";
}

std::array<uint8_t, kIndexFileHeaderSize> EncodeIndexFileHeader(uint32_t version) {
  std::array<uint8_t, kIndexFileHeaderSize> h{};
  std::memcpy(h.data(), kIndexFileMagic.data(), kIndexFileMagic.size());
  Put<uint32_t>(h.data() + 8, version);
  Put<uint32_t>(h.data() + 12, Crc32c(h.data(), 12));
  return h;
}

Result<uint32_t> CheckIndexFileHeader(std::span<const uint8_t> bytes) {
  if (bytes.size() < kIndexFileHeaderSize) {
    return Corrupt("index file header: " + std::to_string(bytes.size()) +
                   " bytes, expected at least " + std::to_string(kIndexFileHeaderSize));
  }
  if (std::memcmp(bytes.data(), kIndexFileMagic.data(), kIndexFileMagic.size()) != 0) {
    return Corrupt("index file header: bytes 0-7 are not the magic \"SOIINDEX\"");
  }
  if (Get<uint32_t>(bytes.data() + 12) != Crc32c(bytes.data(), 12)) {
    return Corrupt("index file header: header CRC32C at byte 12 does not match bytes 0-11");
  }
  const auto version = Get<uint32_t>(bytes.data() + 8);
  if (version < kOldestIndexFileVersion || version > kIndexFileVersion) {
    return Unsupported("index file header: format version " + std::to_string(version) +
                       " at byte 8 is not supported (this build reads versions " +
                       std::to_string(kOldestIndexFileVersion) + " to " +
                       std::to_string(kIndexFileVersion) + ")");
  }
  return version;
}

void EncodeCommitRecord(uint64_t frames_committed, uint32_t records_in_block,
                        std::vector<uint8_t>& out) {
  const size_t start = out.size();
  out.resize(start + kCommitRecordSize, 0);
  uint8_t* h = out.data() + start;
  PutHeader(h, kCommitMagic, kCommitVersion, kCommitPayloadSize);
  Put<uint64_t>(h + kRecordHeaderSize, frames_committed);
  Put<uint32_t>(h + kRecordHeaderSize + 8, records_in_block);
  const size_t covered = kRecordHeaderSize + kCommitPayloadSize;
  Put<uint32_t>(h + covered, Crc32c(h, covered));
}

size_t EncodedRecordSize(const FrameRecord& record) {
  return kRecordHeaderSize + kFixedPayloadSize + record.detections.size() * kDetectionSize +
         kRecordTrailerSize;
}

Status EncodeRecord(const FrameRecord& r, std::vector<uint8_t>& out) {
  if (r.detections.size() > kMaxDetections) {
    return InvalidArgument("frame " + std::to_string(r.frame_number) + ": " +
                           std::to_string(r.detections.size()) + " fiducial detections, at most " +
                           std::to_string(kMaxDetections) + " fit in a record");
  }
  const size_t start = out.size();
  const size_t payload_len = kFixedPayloadSize + r.detections.size() * kDetectionSize;
  out.resize(start + kRecordHeaderSize + payload_len + kRecordTrailerSize, 0);
  uint8_t* h = out.data() + start;
  PutHeader(h, kRecordMagic, kRecordVersion, payload_len);

  uint8_t* p = h + kRecordHeaderSize;
  Put(p + kOffFrameNumber, r.frame_number);
  Put(p + kOffCaptureTime, r.capture_time_ns);
  Put(p + kOffExposure, r.exposure_us);
  Put(p + kOffGain, r.gain);
  Put(p + kOffFlags, r.flags);
  Put(p + kOffSegmentId, r.segment_id);
  Put(p + kOffSegmentOffset, r.segment_offset);
  Put(p + kOffFrameLength, r.frame_length);
  Put(p + kOffFrameCrc, r.frame_crc32c);
  Put(p + kOffEncoderLeft, r.encoder_left);
  Put(p + kOffEncoderRight, r.encoder_right);
  Put(p + kOffOdomX, r.odom_x);
  Put(p + kOffOdomY, r.odom_y);
  Put(p + kOffOdomTheta, r.odom_theta);
  std::memcpy(p + kOffPosition, r.position.data(), sizeof(r.position));
  std::memcpy(p + kOffOrientation, r.orientation.data(), sizeof(r.orientation));
  std::memcpy(p + kOffCovariance, r.covariance.data(), sizeof(r.covariance));
  Put(p + kOffDetectionCount, static_cast<uint16_t>(r.detections.size()));
  for (size_t i = 0; i < r.detections.size(); ++i) {
    const FiducialDetection& d = r.detections[i];
    uint8_t* q = p + kFixedPayloadSize + i * kDetectionSize;
    Put(q + kDetFamily, d.family_id);
    Put(q + kDetTagId, d.tag_id);
    std::memcpy(q + kDetCorners, d.corners.data(), sizeof(d.corners));
    std::memcpy(q + kDetCentre, d.centre.data(), sizeof(d.centre));
    Put(q + kDetMargin, d.decision_margin);
  }
  const size_t covered = kRecordHeaderSize + payload_len;
  Put<uint32_t>(h + covered, Crc32c(h, covered));
  return Status::Ok();
}

Result<FrameRecord> DecodePayload(std::span<const uint8_t> payload) {
  if (payload.size() < kFixedPayloadSize) {
    return ParseError("payload_length " + std::to_string(payload.size()) +
                      " is below the fixed part (" + std::to_string(kFixedPayloadSize) + ")");
  }
  const uint8_t* p = payload.data();
  FrameRecord r;
  r.frame_number = Get<uint64_t>(p + kOffFrameNumber);
  r.capture_time_ns = Get<int64_t>(p + kOffCaptureTime);
  r.exposure_us = Get<uint32_t>(p + kOffExposure);
  r.gain = Get<float>(p + kOffGain);
  r.flags = Get<uint32_t>(p + kOffFlags);
  r.segment_id = Get<uint32_t>(p + kOffSegmentId);
  r.segment_offset = Get<uint64_t>(p + kOffSegmentOffset);
  r.frame_length = Get<uint32_t>(p + kOffFrameLength);
  r.frame_crc32c = Get<uint32_t>(p + kOffFrameCrc);
  r.encoder_left = Get<int64_t>(p + kOffEncoderLeft);
  r.encoder_right = Get<int64_t>(p + kOffEncoderRight);
  r.odom_x = Get<double>(p + kOffOdomX);
  r.odom_y = Get<double>(p + kOffOdomY);
  r.odom_theta = Get<double>(p + kOffOdomTheta);
  std::memcpy(r.position.data(), p + kOffPosition, sizeof(r.position));
  std::memcpy(r.orientation.data(), p + kOffOrientation, sizeof(r.orientation));
  std::memcpy(r.covariance.data(), p + kOffCovariance, sizeof(r.covariance));
  const auto count = Get<uint16_t>(p + kOffDetectionCount);
  const size_t expected = kFixedPayloadSize + size_t{count} * kDetectionSize;
  if (count > kMaxDetections || expected != payload.size()) {
    return ParseError("detection_count " + std::to_string(count) + " needs a payload of " +
                      std::to_string(expected) + " bytes, payload_length is " +
                      std::to_string(payload.size()));
  }
  // Reserved bytes are zero in version 1, so a later version can give them a meaning.
  if (Get<uint16_t>(p + kOffReserved16) != 0 || Get<uint32_t>(p + kOffReserved32) != 0) {
    return ParseError("reserved (payload bytes 434-439) is not zero");
  }
  if (r.segment_offset > UINT64_MAX - r.frame_length) {
    return ParseError("segment_offset " + std::to_string(r.segment_offset) +
                      " plus frame_length overflows");
  }
  r.detections.resize(count);
  for (size_t i = 0; i < count; ++i) {
    FiducialDetection& d = r.detections[i];
    const uint8_t* q = p + kFixedPayloadSize + i * kDetectionSize;
    if (Get<uint16_t>(q + kDetReserved) != 0) {
      return ParseError("detections[" + std::to_string(i) + "].reserved is not zero");
    }
    d.family_id = Get<uint16_t>(q + kDetFamily);
    d.tag_id = Get<uint32_t>(q + kDetTagId);
    std::memcpy(d.corners.data(), q + kDetCorners, sizeof(d.corners));
    std::memcpy(d.centre.data(), q + kDetCentre, sizeof(d.centre));
    d.decision_margin = Get<float>(q + kDetMargin);
  }
  return r;
}

std::string FieldAtRecordOffset(size_t offset, size_t record_size) {
  if (offset < kHdrVersion) return "magic";
  if (offset < kHdrFlags) return "record_version";
  if (offset < kHdrLength) return "header_flags";
  if (offset < kHdrCrc) return "payload_length";
  if (offset < kRecordHeaderSize) return "header_crc";
  if (record_size >= kRecordHeaderSize + kRecordTrailerSize &&
      offset >= record_size - kRecordTrailerSize) {
    return "record_crc";
  }
  return PayloadField(offset - kRecordHeaderSize);
}

Result<IndexScan> ParseIndex(std::span<const uint8_t> bytes) {
  IndexScan scan;
  SOI_ASSIGN_OR_RETURN(scan.index_version, CheckIndexFileHeader(bytes));
  scan.index_size = bytes.size();
  if (scan.index_version >= 2) scan.committed_end = kIndexFileHeaderSize;
  // Since the previous commit record: frame records, and whether anything was damaged.
  uint64_t block_records = 0;
  size_t block_issues = 0;
  // An upper bound from the smallest record size, so entries never reallocate.
  scan.entries.reserve((bytes.size() - kIndexFileHeaderSize) /
                       (kRecordHeaderSize + kFixedPayloadSize + kRecordTrailerSize));
  const uint8_t* base = bytes.data();
  const size_t n = bytes.size();
  size_t pos = kIndexFileHeaderSize;
  uint64_t record_number = 0;

  auto after_frame = [&scan]() -> std::string {
    if (scan.entries.empty()) return " (before the first good record)";
    return " (after frame " + std::to_string(scan.entries.back().record.frame_number) + ")";
  };
  auto torn = [&](size_t at, const std::string& why) {
    scan.torn_tail_offset = at;
    scan.records_seen = record_number;
    Issue is;
    is.kind = IssueKind::kTornTail;
    is.record_number = record_number;
    is.record_offset = at;
    is.byte_offset = at;
    is.byte_length = n - at;
    is.message = "torn tail at byte " + std::to_string(at) + " of the index, record " +
                 std::to_string(record_number) + after_frame() + ": " + why + "; " +
                 std::to_string(n - at) + " bytes to trim";
    scan.issues.push_back(std::move(is));
  };

  while (pos < n) {
    const size_t left = n - pos;
    if (left < kRecordHeaderSize) {
      torn(pos, "partial record header (" + std::to_string(left) + " of " +
                    std::to_string(kRecordHeaderSize) + " bytes)");
      FinishTail(scan);
      return scan;
    }
    const Header h = ReadHeader(base + pos);
    if (HeaderValid(h, base + pos)) {
      const size_t size = kRecordHeaderSize + h.payload_length + kRecordTrailerSize;
      if (size > left) {
        // A record cut short is a torn tail when nothing valid follows; otherwise its header is
        // a false match inside damaged bytes and the damage is reported at the next step.
        const size_t next = FindNextHeader(bytes, pos + 1);
        if (next == std::string_view::npos) {
          torn(pos, "partial record (" + std::to_string(left) + " of " + std::to_string(size) +
                        " bytes)");
          FinishTail(scan);
          return scan;
        }
        Issue is;
        is.kind = IssueKind::kCorruptRecord;
        is.record_number = record_number;
        is.record_offset = pos;
        is.byte_offset = pos;
        is.byte_length = next - pos;
        is.message = "record " + std::to_string(record_number) + " at byte " + std::to_string(pos) +
                     after_frame() +
                     ": payload_length runs past the end "
                     "of the index; resynchronised at byte " +
                     std::to_string(next);
        scan.issues.push_back(std::move(is));
        ++record_number;
        pos = next;
        continue;
      }
      const size_t covered = size - kRecordTrailerSize;
      const auto stored = Get<uint32_t>(base + pos + covered);
      const std::span<const uint8_t> rec(base + pos, size);
      Issue is;
      is.kind = IssueKind::kCorruptRecord;
      is.record_number = record_number;
      is.record_offset = pos;
      is.byte_offset = pos;
      is.byte_length = size;
      const bool crc_ok = stored == Crc32c(rec.data(), covered);
      if (h.magic == kCommitMagic && crc_ok && h.flags == 0 && h.version == kCommitVersion &&
          scan.index_version >= 2) {
        // It vouches for its block when nothing in the block was damaged and the count agrees.
        const auto in_block = Get<uint32_t>(base + pos + kRecordHeaderSize + 8);
        if (scan.issues.size() == block_issues && in_block == block_records) {
          scan.committed_end = pos + size;
        }
        block_records = 0;
        block_issues = scan.issues.size();
        pos += size;
        continue;
      }
      if (!crc_ok) {
        uint64_t at = pos;
        is.field = LocateField(rec.first(covered), stored, size, 0, &at);
        is.message = "record " + std::to_string(record_number) + " at byte " + std::to_string(pos) +
                     after_frame() + ": record CRC32C mismatch";
        if (!is.field.empty()) {
          is.byte_offset = pos + at;
          is.byte_length = 1;
          is.message += "; damaged byte " + std::to_string(pos + at) + " in field " + is.field;
        }
        scan.issues.push_back(std::move(is));
      } else if (h.flags != 0) {
        is.field = "header_flags";
        is.message = "record " + std::to_string(record_number) + " at byte " + std::to_string(pos) +
                     ": header_flags " + std::to_string(h.flags) + " set, version 1 defines none";
        scan.issues.push_back(std::move(is));
      } else if (h.version != kRecordVersion) {
        is.field = "record_version";
        is.message = "record " + std::to_string(record_number) + " at byte " + std::to_string(pos) +
                     ": record version " + std::to_string(h.version) +
                     " is not supported (this build reads " + std::to_string(kRecordVersion) + ")";
        scan.issues.push_back(std::move(is));
      } else {
        auto rec_or = DecodePayload(rec.subspan(kRecordHeaderSize, h.payload_length));
        if (!rec_or.ok()) {
          // Decode messages start with the field they are about.
          const std::string& m = rec_or.status().message();
          is.field = m.substr(0, m.find(' '));
          is.message = "record " + std::to_string(record_number) + " at byte " +
                       std::to_string(pos) + ": " + rec_or.status().message();
          scan.issues.push_back(std::move(is));
        } else {
          IndexEntry e;
          e.record = std::move(rec_or).value();
          e.record_number = record_number;
          e.index_offset = pos;
          e.record_size = static_cast<uint32_t>(size);
          scan.entries.push_back(std::move(e));
          ++block_records;
        }
      }
      ++record_number;
      pos += size;
      continue;
    }
    // Bad header: skip to the next valid one.
    const size_t next = FindNextHeader(bytes, pos + 1);
    const bool all_zero =
        std::all_of(base + pos, base + (next == std::string_view::npos ? n : next),
                    [](uint8_t b) { return b == 0; });
    if (next == std::string_view::npos) {
      torn(pos, all_zero ? "zero-filled bytes where a record header was expected"
                         : "no valid record header in the remaining bytes");
      FinishTail(scan);
      return scan;
    }
    Issue is;
    is.kind = IssueKind::kCorruptRecord;
    is.record_number = record_number;
    is.record_offset = pos;
    is.byte_offset = pos;
    is.byte_length = next - pos;
    uint64_t at = 0;
    const std::string field = LocateField(std::span<const uint8_t>(base + pos, kHeaderCovered),
                                          h.header_crc, next - pos, 0, &at);
    is.message = "record " + std::to_string(record_number) + " at byte " + std::to_string(pos) +
                 after_frame() + ": record header damaged";
    if (!field.empty()) {
      is.field = field;
      is.byte_offset = pos + at;
      is.byte_length = 1;
      is.message += "; damaged byte " + std::to_string(pos + at) + " in field " + field;
    }
    is.message += "; skipped " + std::to_string(next - pos) + " bytes to the next record at byte " +
                  std::to_string(next);
    scan.issues.push_back(std::move(is));
    ++record_number;
    pos = next;
  }
  scan.torn_tail_offset = n;
  scan.records_seen = record_number;
  FinishTail(scan);
  return scan;
}

}  // namespace soi::dataset
