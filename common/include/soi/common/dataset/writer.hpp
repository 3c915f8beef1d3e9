// DatasetWriter: appends frames to a dataset directory during a capture run.
//
// Write order per frame: the JPEG bytes to the current segment, then the index record. A frame
// is *committed* once its index record is durable: a commit fdatasyncs the segment, fsyncs the
// directory when a segment was created, appends a commit record to the index (version 2), then
// fdatasyncs the index, so a durable record never points at bytes that are not, and a reader
// knows that damage after the last commit record is an uncommitted tail. Nothing is ever rewritten
// in place, so a crash, a power cut or a full disk cannot damage committed frames; a failed append
// is rolled back (ftruncate) so the writer stays usable, and a failed fdatasync makes the writer
// refuse further work (the kernel may have dropped the dirty pages, so retrying would lie).
//
// Bound to one thread (not thread-safe). The time policy is checked on each Append; a writer that
// stops appending keeps its uncommitted frames until Commit() or Close().
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/dataset/file_layer.hpp"
#include "soi/common/dataset/metadata.hpp"
#include "soi/common/dataset/record.hpp"

namespace soi::dataset {

struct DurabilityPolicy {
  uint32_t every_frames = 1;                    // commit after this many frames; 0 = off
  std::chrono::milliseconds every_interval{0};  // commit when this long since the last; 0 = off
};

struct WriterOptions {
  uint64_t segment_max_bytes = uint64_t{1} << 30;  // roll to a new segment past this size
  DurabilityPolicy durability;
  // Monotonic clock for the time policy; steady_clock when empty (tests inject their own).
  std::function<std::chrono::nanoseconds()> clock;
  // Where the files go; the real file system when null (tests put a failing disk here). Not
  // owned; it must outlive the writer.
  FileLayer* files = nullptr;

  // Empty when valid, else what is wrong.
  Status Validate() const;
};

class DatasetWriter {
 public:
  // Creates a dataset in `dir` (made if missing); fails if it already holds a dataset. What an
  // interrupted Create left (an index without records and empty segments, but no metadata.json:
  // nothing was ever committed there) is replaced.
  static Result<std::unique_ptr<DatasetWriter>> Create(const std::filesystem::path& dir,
                                                       const Metadata& metadata,
                                                       const WriterOptions& options = {});
  // Opens an existing dataset to append to it. A torn tail is a FailedPrecondition: trim it
  // first (RepairDataset, `soi dataset check --repair`).
  static Result<std::unique_ptr<DatasetWriter>> OpenForAppend(const std::filesystem::path& dir,
                                                              const WriterOptions& options = {});

  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;
  // Commits and closes; errors are lost, so call Close() to see them.
  ~DatasetWriter();

  // Appends one frame. The record's segment_id, segment_offset, frame_length and frame_crc32c
  // are filled in here (whatever the caller put there is replaced). Commits when the policy says;
  // when that commit fails the frame stays appended (appended_frames() counts it), uncommitted.
  Status Append(const FrameRecord& record, std::span<const uint8_t> jpeg);
  // Makes every appended frame durable.
  Status Commit();
  // Commit, then release the files. Further calls fail.
  Status Close();

  // Frames in the dataset (including those there before OpenForAppend) that are durable.
  uint64_t committed_frames() const { return committed_; }
  uint64_t appended_frames() const { return appended_; }
  uint32_t segment_id() const { return segment_id_; }
  // The record last appended, with its location fields filled in.
  const FrameRecord& last_record() const { return last_record_; }

 private:
  struct Files;
  DatasetWriter(std::filesystem::path dir, WriterOptions options);
  std::chrono::nanoseconds Now() const;
  Status OpenSegment(uint32_t id, bool truncate);
  Status Fail(Status st);
  FileLayer& files() const { return *options_.files; }

  std::filesystem::path dir_;
  WriterOptions options_;
  std::unique_ptr<Files> files_;
  Status failed_;
  uint32_t segment_id_ = 0;
  uint64_t segment_size_ = 0;
  uint64_t index_size_ = 0;
  uint64_t appended_ = 0;
  uint64_t committed_ = 0;
  uint32_t index_version_ = kIndexFileVersion;
  uint32_t records_since_commit_ = 0;  // frame records after the last commit record
  bool dir_dirty_ = false;
  bool closed_ = false;
  std::chrono::nanoseconds last_commit_{0};
  FrameRecord last_record_;
  std::vector<uint8_t> buf_;
};

}  // namespace soi::dataset
