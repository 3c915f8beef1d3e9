// DatasetReader: opens a dataset directory, validates its metadata and index, and gives random
// access to frames; CheckDataset verifies every record and frame; RepairDataset trims a torn tail
// so that a writer can append again.
//
// A DatasetReader is immutable after Open; its const methods may be called from several threads
// (ReadFrame uses pread only). Check and Repair must not run while a writer has the dataset open.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/dataset/metadata.hpp"
#include "soi/common/dataset/record.hpp"

namespace soi::dataset {

struct SegmentInfo {
  uint32_t id = 0;
  bool present = false;
  uint64_t file_size = 0;
  uint64_t referenced_bytes = 0;  // sum of frame lengths of good records in this segment
  uint64_t frames = 0;
};

// Called with (done, total) units of work as a long operation advances.
using ProgressFn = std::function<void(uint64_t done, uint64_t total)>;

class DatasetReader {
 public:
  // Reads metadata (unknown format version -> kUnsupported) and the index. Damage inside the
  // index does not fail Open: it is listed in issues(), and the good frames stay readable.
  static Result<std::unique_ptr<DatasetReader>> Open(const std::filesystem::path& dir);
  ~DatasetReader();
  DatasetReader(const DatasetReader&) = delete;
  DatasetReader& operator=(const DatasetReader&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  const Metadata& metadata() const { return metadata_; }
  // Good records whose frame bytes are present in their segment, in index order.
  size_t frame_count() const { return entries_.size(); }
  const std::vector<IndexEntry>& entries() const { return entries_; }
  const FrameRecord& record(size_t k) const { return entries_.at(k).record; }
  // Frame k's bytes, checked against the record's CRC32C (kCorrupt names frame, segment, byte).
  Result<std::vector<uint8_t>> ReadFrame(size_t k) const;

  // Damage found while opening: corrupt records, missing frames, torn tail.
  const std::vector<Issue>& issues() const { return issues_; }
  bool has_torn_tail() const { return torn_tail_offset_ < index_size_; }
  uint64_t torn_tail_offset() const { return torn_tail_offset_; }
  uint64_t index_size() const { return index_size_; }
  const std::vector<SegmentInfo>& segments() const { return segments_; }
  // The index format version, and (version 2) where the last vouching commit record ends: good
  // records from there on were appended but never committed (IndexScan::committed_end).
  uint32_t index_version() const { return index_version_; }
  uint64_t committed_end() const { return committed_end_; }

 private:
  struct Segments;
  DatasetReader();

  std::filesystem::path dir_;
  Metadata metadata_;
  std::vector<IndexEntry> entries_;
  std::vector<Issue> issues_;
  uint64_t index_size_ = 0;
  uint64_t torn_tail_offset_ = 0;
  uint32_t index_version_ = 0;
  uint64_t committed_end_ = 0;
  std::vector<SegmentInfo> segments_;
  std::unique_ptr<Segments> fds_;
};

struct CheckReport {
  uint64_t records_seen = 0;  // good plus damaged records in the index
  uint64_t frames_checked = 0;
  uint64_t frames_ok = 0;
  uint64_t frame_bytes_checked = 0;
  std::vector<Issue> issues;  // open-time issues plus frame CRC failures, in index order
  uint64_t index_size = 0;
  uint64_t torn_tail_offset = 0;  // == index_size when there is no torn tail
  bool has_torn_tail() const { return torn_tail_offset < index_size; }
  // Damage other than a torn tail.
  bool has_corruption() const;
};

// Verifies every record and every frame's CRC32C. A run of frames at the end of the index whose
// bytes fail their CRC is part of the torn tail (after a power cut unsynced data may read back as
// zeros); elsewhere it is a kCorruptFrame.
Result<CheckReport> CheckDataset(const std::filesystem::path& dir, const ProgressFn& progress = {});

struct RepairReport {
  CheckReport before;
  uint64_t index_bytes_trimmed = 0;
  uint64_t records_trimmed = 0;  // good records dropped with the tail (frames never durable)
  uint64_t segment_bytes_trimmed = 0;
  std::vector<uint32_t> segments_removed;
};

// Trims the torn tail: truncates the index after the last whole record, truncates the last
// referenced segment after its last referenced frame, removes later segments, and makes all of
// it durable. Corruption elsewhere is left as is (it is reported, never silently dropped).
// Its changes go through `files` (the real file system by default).
Result<RepairReport> RepairDataset(const std::filesystem::path& dir,
                                   const ProgressFn& progress = {},
                                   FileLayer& files = PosixFileLayer());

}  // namespace soi::dataset
