// DatasetWriter, DatasetReader, CheckDataset and RepairDataset on real files.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "dataset_test_util.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/dataset/writer.hpp"

namespace soi::dataset {
namespace {

using testing::MakeFrame;
using testing::MakeMetadata;
using testing::MakeRecord;
using testing::TempDir;

std::vector<FrameRecord> WriteFrames(const std::filesystem::path& dir, uint64_t first, int count,
                                     const WriterOptions& opt, bool create = true) {
  auto w = create ? DatasetWriter::Create(dir, MakeMetadata(), opt)
                  : DatasetWriter::OpenForAppend(dir, opt);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  std::vector<FrameRecord> written;
  if (!w.ok()) return written;
  for (int i = 0; i < count; ++i) {
    const uint64_t n = first + static_cast<uint64_t>(i);
    EXPECT_TRUE((*w)->Append(MakeRecord(n), MakeFrame(n, 100, 3000)).ok());
    written.push_back((*w)->last_record());
  }
  EXPECT_TRUE((*w)->Close().ok());
  return written;
}

void FlipByte(const std::filesystem::path& p, uint64_t offset, uint8_t mask) {
  std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  f.get(c);
  c = static_cast<char>(static_cast<uint8_t>(c) ^ mask);
  f.seekp(static_cast<std::streamoff>(offset));
  f.put(c);
}

TEST(Dataset, RoundTripBitExactAcrossSegments) {
  TempDir tmp("ds-roundtrip");
  WriterOptions opt;
  opt.segment_max_bytes = 20000;  // several segments
  opt.durability.every_frames = 7;
  const auto written = WriteFrames(tmp.path(), 0, 60, opt);
  auto r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ((*r)->metadata(), MakeMetadata());
  ASSERT_EQ((*r)->frame_count(), 60u);
  EXPECT_TRUE((*r)->issues().empty());
  EXPECT_GT((*r)->segments().size(), 3u);
  for (size_t k = 0; k < 60; ++k) {
    EXPECT_EQ((*r)->record(k), written[k]);
    EXPECT_TRUE(testing::SameContent((*r)->record(k), MakeRecord(k)));
    auto f = (*r)->ReadFrame(k);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(*f, MakeFrame(k, 100, 3000));
  }
  // Random access in any order.
  auto f = (*r)->ReadFrame(41);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(*f, MakeFrame(41, 100, 3000));
  EXPECT_EQ((*r)->ReadFrame(60).status().code(), StatusCode::kInvalidArgument);
  auto check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  EXPECT_EQ(check->frames_ok, 60u);
  EXPECT_FALSE(check->has_corruption());
  EXPECT_FALSE(check->has_torn_tail());
}

TEST(Dataset, AppendResumesAndSegmentsRoll) {
  TempDir tmp("ds-append");
  WriterOptions opt;
  opt.segment_max_bytes = 10000;
  auto a = WriteFrames(tmp.path(), 0, 10, opt);
  auto b = WriteFrames(tmp.path(), 10, 10, opt, /*create=*/false);
  auto r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok());
  ASSERT_EQ((*r)->frame_count(), 20u);
  for (size_t k = 0; k < 20; ++k) {
    auto f = (*r)->ReadFrame(k);
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(*f, MakeFrame(k, 100, 3000));
  }
  EXPECT_EQ((*r)->record(10), b[0]);
  // Creating over an existing dataset is refused.
  auto again = DatasetWriter::Create(tmp.path(), MakeMetadata());
  EXPECT_EQ(again.status().code(), StatusCode::kFailedPrecondition);
}

TEST(Dataset, CommitCountsFollowThePolicy) {
  TempDir tmp("ds-policy");
  std::chrono::nanoseconds now{0};
  WriterOptions opt;
  opt.durability.every_frames = 5;
  opt.durability.every_interval = std::chrono::milliseconds(100);
  opt.clock = [&now] { return now; };
  auto w = DatasetWriter::Create(tmp.path(), MakeMetadata(), opt);
  ASSERT_TRUE(w.ok());
  for (uint64_t n = 0; n < 4; ++n)
    ASSERT_TRUE((*w)->Append(MakeRecord(n), MakeFrame(n, 10, 20)).ok());
  EXPECT_EQ((*w)->committed_frames(), 0u);
  EXPECT_EQ((*w)->appended_frames(), 4u);
  ASSERT_TRUE((*w)->Append(MakeRecord(4), MakeFrame(4, 10, 20)).ok());
  EXPECT_EQ((*w)->committed_frames(), 5u);  // by count
  ASSERT_TRUE((*w)->Append(MakeRecord(5), MakeFrame(5, 10, 20)).ok());
  EXPECT_EQ((*w)->committed_frames(), 5u);
  now += std::chrono::milliseconds(100);
  ASSERT_TRUE((*w)->Append(MakeRecord(6), MakeFrame(6, 10, 20)).ok());
  EXPECT_EQ((*w)->committed_frames(), 7u);  // by time
  ASSERT_TRUE((*w)->Append(MakeRecord(7), MakeFrame(7, 10, 20)).ok());
  ASSERT_TRUE((*w)->Commit().ok());
  EXPECT_EQ((*w)->committed_frames(), 8u);
  ASSERT_TRUE((*w)->Close().ok());
  EXPECT_EQ((*w)->Append(MakeRecord(8), MakeFrame(8, 10, 20)).code(),
            StatusCode::kFailedPrecondition);
}

TEST(Dataset, FlippedIndexByteIsNamedAndTheRestStaysReadable) {
  TempDir tmp("ds-flip");
  const auto written = WriteFrames(tmp.path(), 0, 10, WriterOptions{});
  auto r0 = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r0.ok());
  const IndexEntry victim = (*r0)->entries()[4];
  r0->reset();
  // Byte 2 of encoder_left (payload offset 48) of record 4.
  const uint64_t at = victim.index_offset + 16 + 48 + 2;
  FlipByte(tmp.path() / kIndexFileName, at, 0x10);

  auto check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->has_corruption());
  EXPECT_FALSE(check->has_torn_tail());
  ASSERT_EQ(check->issues.size(), 1u);
  const Issue& is = check->issues[0];
  EXPECT_EQ(is.kind, IssueKind::kCorruptRecord);
  EXPECT_EQ(is.record_number, 4u);
  EXPECT_EQ(is.byte_offset, at);
  EXPECT_EQ(is.field, "encoder_left");
  EXPECT_NE(is.message.find("record 4"), std::string::npos) << is.message;
  EXPECT_NE(is.message.find("encoder_left"), std::string::npos) << is.message;
  EXPECT_EQ(check->frames_ok, 9u);

  auto r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok());
  ASSERT_EQ((*r)->frame_count(), 9u);
  for (size_t k = 0; k < 9; ++k) {
    const uint64_t n = k < 4 ? k : k + 1;
    EXPECT_EQ((*r)->record(k), written[n]);
    auto f = (*r)->ReadFrame(k);
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(*f, MakeFrame(n, 100, 3000));
  }
  // Repair leaves middle corruption alone (reported, never dropped silently).
  auto rep = RepairDataset(tmp.path());
  ASSERT_TRUE(rep.ok());
  EXPECT_EQ(rep->index_bytes_trimmed, 0u);
}

TEST(Dataset, FlippedFrameByteIsReportedByFrameAndSegment) {
  TempDir tmp("ds-frameflip");
  WriteFrames(tmp.path(), 0, 5, WriterOptions{});
  auto r0 = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r0.ok());
  const FrameRecord rec = (*r0)->record(2);
  FlipByte(tmp.path() / SegmentFileName(rec.segment_id), rec.segment_offset + 17, 0x01);
  auto f = (*r0)->ReadFrame(2);
  EXPECT_EQ(f.status().code(), StatusCode::kCorrupt);
  EXPECT_NE(f.status().message().find("frame 2"), std::string::npos) << f.status().message();
  EXPECT_NE(f.status().message().find("segment-000000.bin"), std::string::npos);
  auto check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  ASSERT_EQ(check->issues.size(), 1u);
  EXPECT_EQ(check->issues[0].kind, IssueKind::kCorruptFrame);
  EXPECT_EQ(check->frames_ok, 4u);
}

TEST(Dataset, TornTailIsReportedTrimmedAndAppendResumes) {
  TempDir tmp("ds-torn");
  WriteFrames(tmp.path(), 0, 6, WriterOptions{});
  const auto index = tmp.path() / kIndexFileName;
  const auto size = std::filesystem::file_size(index);
  // A partial record: half of another record's bytes.
  {
    std::vector<uint8_t> rec;
    ASSERT_TRUE(EncodeRecord(MakeRecord(6), rec).ok());
    std::ofstream out(index, std::ios::app | std::ios::binary);
    out.write(reinterpret_cast<const char*>(rec.data()),
              static_cast<std::streamsize>(rec.size() / 2));
  }
  auto r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ((*r)->frame_count(), 6u);
  EXPECT_TRUE((*r)->has_torn_tail());
  EXPECT_EQ((*r)->torn_tail_offset(), size);
  r->reset();
  EXPECT_EQ(DatasetWriter::OpenForAppend(tmp.path()).status().code(),
            StatusCode::kFailedPrecondition);

  auto rep = RepairDataset(tmp.path());
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  EXPECT_TRUE(rep->before.has_torn_tail());
  EXPECT_GT(rep->index_bytes_trimmed, 0u);
  EXPECT_EQ(std::filesystem::file_size(index), size);
  WriteFrames(tmp.path(), 6, 3, WriterOptions{}, /*create=*/false);
  auto check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  EXPECT_EQ(check->frames_ok, 9u);
  EXPECT_TRUE(check->issues.empty());
}

TEST(Dataset, RecordWhoseFrameBytesAreMissingIsTornTail) {
  TempDir tmp("ds-missing");
  WriterOptions opt;
  opt.segment_max_bytes = 5000;
  WriteFrames(tmp.path(), 0, 8, opt);
  auto r0 = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r0.ok());
  const FrameRecord last = (*r0)->record(7);
  const uint64_t last_offset = (*r0)->entries()[7].index_offset;
  r0->reset();
  // As after a power cut during the last commit: the record reached the disk, its commit record
  // and the tail of its frame did not.
  std::filesystem::resize_file(tmp.path() / SegmentFileName(last.segment_id),
                               last.segment_offset + last.frame_length / 2);
  std::filesystem::resize_file(
      tmp.path() / kIndexFileName,
      std::filesystem::file_size(tmp.path() / kIndexFileName) - kCommitRecordSize);
  auto r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ((*r)->frame_count(), 7u);
  EXPECT_EQ((*r)->torn_tail_offset(), last_offset);
  ASSERT_FALSE((*r)->issues().empty());
  EXPECT_EQ((*r)->issues().back().kind, IssueKind::kTornTail);
  EXPECT_NE((*r)->issues().back().message.find("frame 7"), std::string::npos);
  r->reset();
  auto rep = RepairDataset(tmp.path());
  ASSERT_TRUE(rep.ok());
  EXPECT_EQ(rep->records_trimmed, 1u);
  auto check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->issues.empty());
  EXPECT_EQ(check->frames_ok, 7u);
}

TEST(Dataset, MetadataVersionAndPathErrorsAreClear) {
  TempDir tmp("ds-meta");
  WriteFrames(tmp.path(), 0, 1, WriterOptions{});
  auto missing = DatasetReader::Open(tmp.path() / "nope");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("nope"), std::string::npos);

  auto j = MetadataToJson(MakeMetadata());
  j["format_version"] = 99;
  {
    std::ofstream out(tmp.path() / kMetadataFileName);
    out << j.dump();
  }
  auto r = DatasetReader::Open(tmp.path());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupported);
  EXPECT_NE(r.status().message().find("format_version 99"), std::string::npos)
      << r.status().message();
  {
    std::ofstream out(tmp.path() / kMetadataFileName);
    out << "{\"format\": \"soi-dataset\", ";
  }
  r = DatasetReader::Open(tmp.path());
  EXPECT_EQ(r.status().code(), StatusCode::kParseError);
  EXPECT_NE(r.status().message().find("metadata.json"), std::string::npos);
}

}  // namespace
}  // namespace soi::dataset
