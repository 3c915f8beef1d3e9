// The index record codec, CRC32C and index parsing, on byte images in memory.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>

#include "dataset_test_util.hpp"
#include "soi/common/dataset/crc32c.hpp"
#include "soi/common/dataset/record.hpp"

namespace soi::dataset {
namespace {

using testing::MakeRecord;

TEST(Crc32c, CheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(Crc32c(s, 9), 0xE3069283u);
  EXPECT_EQ(Crc32c(s, 0), 0u);
}

TEST(Crc32c, ExtendEqualsWhole) {
  std::vector<uint8_t> data(1000);
  std::mt19937 rng(7);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  for (size_t split : {0, 1, 7, 8, 9, 500, 999, 1000}) {
    EXPECT_EQ(Crc32cExtend(Crc32c(data.data(), split), data.data() + split, data.size() - split),
              Crc32c(data.data(), data.size()))
        << "split at " << split;
  }
}

// The portable path (what a cart without SSE 4.2, an arm64 board, runs) against the whole-buffer
// CRC at every split, whichever path this machine takes by default.
TEST(Crc32c, PortablePathExtendsLikeTheWhole) {
  std::vector<uint8_t> data(1000);
  std::mt19937 rng(9);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  const uint32_t whole = Crc32c(data.data(), data.size());
  EXPECT_EQ(internal::Crc32cExtendPortable(0, data.data(), data.size()), whole);
  for (size_t split : {0, 1, 7, 8, 9, 500, 999, 1000}) {
    const uint32_t head = internal::Crc32cExtendPortable(0, data.data(), split);
    EXPECT_EQ(internal::Crc32cExtendPortable(head, data.data() + split, data.size() - split), whole)
        << "split at " << split;
  }
}

TEST(Crc32c, LocatesASingleDamagedByte) {
  std::vector<uint8_t> data(300);
  std::mt19937 rng(11);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  const uint32_t crc = Crc32c(data);
  EXPECT_EQ(LocateSingleByteError(data, crc), -1);
  for (size_t at : {0, 1, 150, 299}) {
    auto bad = data;
    bad[at] ^= static_cast<uint8_t>(1 + rng() % 255);
    EXPECT_EQ(LocateSingleByteError(bad, crc), static_cast<int64_t>(at));
  }
  // Damage in the stored CRC itself.
  EXPECT_EQ(LocateSingleByteError(data, crc ^ 0x00FF0000u), 302);
}

TEST(Record, RoundTripEveryField) {
  for (uint64_t n = 0; n < 50; ++n) {
    FrameRecord r = MakeRecord(n, 12);
    r.segment_id = static_cast<uint32_t>(n * 3);
    r.segment_offset = n * 123456789ull;
    r.frame_length = static_cast<uint32_t>(n * 1000 + 1);
    r.frame_crc32c = static_cast<uint32_t>(n * 0x01010101u);
    std::vector<uint8_t> buf;
    ASSERT_TRUE(EncodeRecord(r, buf).ok());
    ASSERT_EQ(buf.size(), EncodedRecordSize(r));
    const auto payload = std::span<const uint8_t>(buf).subspan(
        kRecordHeaderSize, buf.size() - kRecordHeaderSize - kRecordTrailerSize);
    auto back = DecodePayload(payload);
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(*back, r);
    // Bit-exact, including the sign of zero and NaN payloads.
    std::vector<uint8_t> again;
    ASSERT_TRUE(EncodeRecord(*back, again).ok());
    EXPECT_EQ(again, buf);
  }
}

TEST(Record, LayoutIsLittleEndianAsDocumented) {
  FrameRecord r;
  r.frame_number = 0x0102030405060708ull;
  r.detections.resize(1);
  r.detections[0].tag_id = 0xA1B2C3D4u;
  std::vector<uint8_t> b;
  ASSERT_TRUE(EncodeRecord(r, b).ok());
  EXPECT_EQ(b.size(), 16u + 440u + 52u + 4u);
  EXPECT_EQ(std::string(b.begin(), b.begin() + 4), "SOIR");
  EXPECT_EQ(b[4], 1);  // record version
  EXPECT_EQ(b[8] | (b[9] << 8), 440 + 52);
  EXPECT_EQ(b[16], 0x08);
  EXPECT_EQ(b[23], 0x01);
  EXPECT_EQ(b[16 + 432], 1);         // detection_count
  EXPECT_EQ(b[16 + 440 + 4], 0xD4);  // detections[0].tag_id low byte
  EXPECT_EQ(FieldAtRecordOffset(10, b.size()), "payload_length");
  EXPECT_EQ(FieldAtRecordOffset(16 + 144 + 8 * 7 + 3, b.size()), "covariance[7]");
  EXPECT_EQ(FieldAtRecordOffset(16 + 440 + 8 + 4 * 5, b.size()), "detections[0].corners[5]");
  EXPECT_EQ(FieldAtRecordOffset(b.size() - 1, b.size()), "record_crc");
}

TEST(Record, RejectsTooManyDetections) {
  FrameRecord r;
  r.detections.resize(kMaxDetections + 1);
  std::vector<uint8_t> b;
  const Status st = EncodeRecord(r, b);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("1025 fiducial detections"), std::string::npos) << st.message();
}

// An index as the writer leaves it: version 2 with a commit record after every
// `commit_every` frame records (0: none), or version 1 (no commit records). `offsets` gets the
// frame records' offsets.
std::vector<uint8_t> MakeIndex(int records, std::vector<size_t>* offsets,
                               uint32_t version = kIndexFileVersion, int commit_every = 1) {
  const auto h = EncodeIndexFileHeader(version);
  std::vector<uint8_t> bytes(h.begin(), h.end());
  for (int i = 0; i < records; ++i) {
    if (offsets != nullptr) offsets->push_back(bytes.size());
    EXPECT_TRUE(EncodeRecord(MakeRecord(static_cast<uint64_t>(i)), bytes).ok());
    if (version >= 2 && commit_every > 0 && (i + 1) % commit_every == 0)
      EncodeCommitRecord(static_cast<uint64_t>(i + 1), static_cast<uint32_t>(commit_every), bytes);
  }
  return bytes;
}

TEST(ParseIndex, CleanIndex) {
  const auto bytes = MakeIndex(20, nullptr);
  auto scan = ParseIndex(bytes);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(scan->entries.size(), 20u);
  EXPECT_TRUE(scan->issues.empty());
  EXPECT_FALSE(scan->has_torn_tail());
  for (size_t i = 0; i < 20; ++i) EXPECT_EQ(scan->entries[i].record, MakeRecord(i));
}

TEST(ParseIndex, BadFileHeaderAndUnknownVersion) {
  auto bytes = MakeIndex(1, nullptr);
  bytes[0] = 'X';
  auto scan = ParseIndex(bytes);
  EXPECT_EQ(scan.status().code(), StatusCode::kCorrupt);
  EXPECT_NE(scan.status().message().find("magic"), std::string::npos);

  auto v3 = MakeIndex(1, nullptr);
  v3[8] = 3;
  const uint32_t crc = Crc32c(v3.data(), 12);
  std::memcpy(v3.data() + 12, &crc, 4);
  scan = ParseIndex(v3);
  EXPECT_EQ(scan.status().code(), StatusCode::kUnsupported);
  EXPECT_NE(scan.status().message().find("version 3"), std::string::npos);
  EXPECT_NE(scan.status().message().find("versions 1 to 2"), std::string::npos);
}

TEST(ParseIndex, EveryTruncationIsATornTailAndKeepsWholeRecords) {
  std::vector<size_t> offsets;
  const auto bytes = MakeIndex(3, &offsets);
  const size_t commit = bytes.size() - kCommitRecordSize;  // the last commit record
  for (size_t cut = offsets[2] + 1; cut < bytes.size(); ++cut) {
    auto scan = ParseIndex(std::span<const uint8_t>(bytes.data(), cut));
    ASSERT_TRUE(scan.ok());
    if (cut == commit) {  // ends after whole frame 2: nothing is damaged
      EXPECT_FALSE(scan->has_torn_tail());
      EXPECT_EQ(scan->entries.size(), 3u);
      continue;
    }
    ASSERT_TRUE(scan->has_torn_tail());
    ASSERT_EQ(scan->issues.size(), 1u);
    EXPECT_EQ(scan->issues[0].kind, IssueKind::kTornTail);
    if (cut < commit) {
      EXPECT_EQ(scan->entries.size(), 2u) << "cut " << cut;
      EXPECT_EQ(scan->torn_tail_offset, offsets[2]);
      EXPECT_EQ(scan->issues[0].record_number, 2u);
    } else {  // frame 2 whole but never committed: it stays readable
      EXPECT_EQ(scan->entries.size(), 3u) << "cut " << cut;
      EXPECT_EQ(scan->torn_tail_offset, commit);
    }
  }
}

// Every single flipped byte in a middle record is detected, named and skipped, in both index
// versions (version 2: the record is followed by its commit record, which it does not cover).
TEST(ParseIndex, FlippedByteInAMiddleRecordIsNamedAndTheRestReadable) {
  for (const uint32_t version : {kOldestIndexFileVersion, kIndexFileVersion}) {
    std::vector<size_t> offsets;
    const auto clean = MakeIndex(5, &offsets, version);
    const size_t begin = offsets[2],
                 end = offsets[3] - (version >= 2 ? kCommitRecordSize : size_t{0});
    std::mt19937 rng(3);
    for (size_t at = begin; at < end; ++at) {
      auto bytes = clean;
      bytes[at] ^= static_cast<uint8_t>(1 + rng() % 255);
      auto scan = ParseIndex(bytes);
      ASSERT_TRUE(scan.ok());
      ASSERT_EQ(scan->entries.size(), 4u) << "flip at " << at << ", version " << version;
      EXPECT_EQ(scan->entries[2].record.frame_number, 3u);
      EXPECT_EQ(scan->entries[3].record, MakeRecord(4));
      EXPECT_FALSE(scan->has_torn_tail()) << "flip at " << at;
      ASSERT_EQ(scan->issues.size(), 1u) << "flip at " << at;
      const Issue& is = scan->issues[0];
      EXPECT_EQ(is.kind, IssueKind::kCorruptRecord);
      EXPECT_EQ(is.record_number, 2u);
      EXPECT_EQ(is.record_offset, begin);
      EXPECT_EQ(is.byte_offset, at) << is.message;
      EXPECT_EQ(is.field, FieldAtRecordOffset(at - begin, end - begin)) << is.message;
      EXPECT_NE(is.message.find("after frame 1"), std::string::npos) << is.message;
    }
  }
}

// A damaged commit record in the middle costs no frame: the next commit vouches for the rest.
TEST(ParseIndex, DamagedCommitRecordInTheMiddleLosesNoFrame) {
  std::vector<size_t> offsets;
  auto bytes = MakeIndex(5, &offsets);
  bytes[offsets[3] - kCommitRecordSize + 20] ^= 0x01;  // the commit after frame 2
  auto scan = ParseIndex(bytes);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(scan->entries.size(), 5u);
  EXPECT_FALSE(scan->has_torn_tail());
  ASSERT_EQ(scan->issues.size(), 1u);
  EXPECT_EQ(scan->issues[0].kind, IssueKind::kCorruptRecord);
  EXPECT_EQ(scan->committed_end, bytes.size());
}

// Version 2: after a power cut the pages of an uncommitted batch persist in any order. Damage
// after the last commit is the torn tail with everything after it, intact records included;
// a commit record that survived its own interrupted sync does not vouch for a damaged block.
TEST(ParseIndex, DamageAfterTheLastCommitIsTornEvenWithIntactRecordsAfterIt) {
  std::vector<size_t> offsets;
  auto committed = MakeIndex(3, &offsets, kIndexFileVersion, 3);  // frames 0-2, one commit
  const size_t commit_end = committed.size();
  for (const bool with_commit : {false, true}) {
    auto bytes = committed;
    std::vector<size_t> more;
    for (uint64_t f = 3; f < 6; ++f) {
      more.push_back(bytes.size());
      ASSERT_TRUE(EncodeRecord(MakeRecord(f), bytes).ok());
    }
    if (with_commit) EncodeCommitRecord(6, 3, bytes);  // reached the disk before frame 3 did
    bytes[more[0] + 200] ^= 0x10;                      // frame 3 torn, frames 4 and 5 intact
    auto scan = ParseIndex(bytes);
    ASSERT_TRUE(scan.ok());
    EXPECT_EQ(scan->committed_end, commit_end);
    EXPECT_EQ(scan->entries.size(), 3u) << "with commit " << with_commit;
    ASSERT_TRUE(scan->has_torn_tail());
    EXPECT_EQ(scan->torn_tail_offset, more[0]);
    ASSERT_EQ(scan->issues.size(), 1u);
    EXPECT_EQ(scan->issues[0].kind, IssueKind::kTornTail);
    EXPECT_NE(scan->issues[0].message.find("2 intact records after the damage were never"),
              std::string::npos)
        << scan->issues[0].message;
  }
  // Version 1 cannot tell: the same damage there is a corrupt record in the middle.
  auto v1 = MakeIndex(6, &offsets, kOldestIndexFileVersion);
  v1[offsets[3] + 200] ^= 0x10;
  auto scan = ParseIndex(v1);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(scan->entries.size(), 5u);
  EXPECT_FALSE(scan->has_torn_tail());
}

TEST(ParseIndex, DamagedLastRecordIsTornTail) {
  std::vector<size_t> offsets;
  auto bytes = MakeIndex(3, &offsets);
  bytes[offsets[2] + 100] ^= 0x40;
  auto scan = ParseIndex(bytes);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(scan->entries.size(), 2u);
  ASSERT_TRUE(scan->has_torn_tail());
  EXPECT_EQ(scan->torn_tail_offset, offsets[2]);
}

TEST(ParseIndex, ZeroFilledTailIsTorn) {
  auto bytes = MakeIndex(2, nullptr);
  const size_t end = bytes.size();
  bytes.resize(end + 4096, 0);
  auto scan = ParseIndex(bytes);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(scan->entries.size(), 2u);
  EXPECT_EQ(scan->torn_tail_offset, end);
  ASSERT_EQ(scan->issues.size(), 1u);
  EXPECT_NE(scan->issues[0].message.find("zero-filled"), std::string::npos);
}

TEST(ParseIndex, HugeLengthFieldDoesNotAllocate) {
  auto bytes = MakeIndex(2, nullptr);
  // A valid-CRC header claiming a payload far past the end and past the limit.
  std::vector<uint8_t> h(16);
  const uint32_t magic = kRecordMagic, len = 0xFFFFFFF0u;
  const uint16_t ver = 1, fl = 0;
  std::memcpy(h.data(), &magic, 4);
  std::memcpy(h.data() + 4, &ver, 2);
  std::memcpy(h.data() + 6, &fl, 2);
  std::memcpy(h.data() + 8, &len, 4);
  const uint32_t crc = Crc32c(h.data(), 12);
  std::memcpy(h.data() + 12, &crc, 4);
  bytes.insert(bytes.end(), h.begin(), h.end());
  auto scan = ParseIndex(bytes);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(scan->entries.size(), 2u);
  EXPECT_TRUE(scan->has_torn_tail());
}

}  // namespace
}  // namespace soi::dataset
