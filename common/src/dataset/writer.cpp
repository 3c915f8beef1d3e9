#include "soi/common/dataset/writer.hpp"

#include <fcntl.h>

#include <system_error>

#include "file_io.hpp"
#include "soi/common/dataset/crc32c.hpp"
#include "soi/common/dataset/reader.hpp"

namespace soi::dataset {

struct DatasetWriter::Files {
  io::UniqueFd index;
  io::UniqueFd segment;
  std::filesystem::path index_path;
  std::filesystem::path segment_path;
};

Status WriterOptions::Validate() const {
  if (segment_max_bytes == 0) return InvalidArgument("segment_max_bytes must be positive");
  if (durability.every_interval.count() < 0)
    return InvalidArgument("durability.every_interval must be >= 0");
  return Status::Ok();
}

DatasetWriter::DatasetWriter(std::filesystem::path dir, WriterOptions options)
    : dir_(std::move(dir)), options_(std::move(options)), files_(std::make_unique<Files>()) {
  if (options_.files == nullptr) options_.files = &PosixFileLayer();
  files_->index_path = dir_ / kIndexFileName;
  last_commit_ = Now();
}

DatasetWriter::~DatasetWriter() {
  if (!closed_) (void)Close();
}

std::chrono::nanoseconds DatasetWriter::Now() const {
  if (options_.clock) return options_.clock();
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::steady_clock::now().time_since_epoch());
}

Status DatasetWriter::Fail(Status st) {
  failed_ = Status(st.code(), st.message() + " (the writer stopped; reopen the dataset to go on)");
  return st;
}

Status DatasetWriter::OpenSegment(uint32_t id, bool truncate) {
  const std::filesystem::path path = dir_ / SegmentFileName(id);
  // A segment past the last referenced one holds no committed bytes, so truncating it is safe.
  SOI_ASSIGN_OR_RETURN(io::UniqueFd fd,
                       io::Open(files(), path, O_WRONLY | O_CREAT | (truncate ? O_TRUNC : 0)));
  SOI_ASSIGN_OR_RETURN(segment_size_, files().FileSize(fd.get(), path));
  files_->segment = std::move(fd);
  files_->segment_path = path;
  segment_id_ = id;
  return Status::Ok();
}

namespace {

// True when `dir` holds what an interrupted Create leaves: no metadata.json, an index of at most
// its header, segments without bytes and perhaps the metadata's temporary file. No frame was
// ever appended there (Create writes the metadata before it returns), so it may be replaced.
bool IsInterruptedCreate(const std::filesystem::path& dir) {
  std::error_code ec;
  if (std::filesystem::exists(dir / kMetadataFileName, ec)) return false;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const uint64_t size = entry.is_regular_file(ec) ? entry.file_size(ec) : UINT64_MAX;
    if (name == kIndexFileName) {
      if (size > kIndexFileHeaderSize) return false;
    } else if (name.starts_with("segment-")) {
      if (size > 0) return false;
    } else if (name != io::TemporaryPathFor(kMetadataFileName).string()) {
      return false;
    }
  }
  return !ec;
}

}  // namespace

Result<std::unique_ptr<DatasetWriter>> DatasetWriter::Create(const std::filesystem::path& dir,
                                                             const Metadata& metadata,
                                                             const WriterOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate().WithContext("writer options"));
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError("creating directory " + dir.string() + ": " + ec.message());
  const bool leftovers = std::filesystem::exists(dir / kIndexFileName);
  if (std::filesystem::exists(dir / kMetadataFileName) ||
      (leftovers && !IsInterruptedCreate(dir))) {
    return FailedPrecondition(dir.string() + " already holds a dataset (" + kMetadataFileName +
                              " or " + kIndexFileName + " exists)");
  }
  std::unique_ptr<DatasetWriter> w(new DatasetWriter(dir, options));
  // O_EXCL when the folder is new: two writers never share one index.
  SOI_ASSIGN_OR_RETURN(w->files_->index,
                       io::Open(w->files(), w->files_->index_path,
                                O_WRONLY | O_CREAT | (leftovers ? O_TRUNC : O_EXCL)));
  const auto header = EncodeIndexFileHeader();
  SOI_RETURN_IF_ERROR(w->files().Pwrite(w->files_->index.get(), header.data(), header.size(), 0,
                                        w->files_->index_path));
  SOI_RETURN_IF_ERROR(w->files().DataSync(w->files_->index.get(), w->files_->index_path));
  w->index_size_ = header.size();
  SOI_RETURN_IF_ERROR(w->OpenSegment(0, true));
  // Metadata last: its atomic write fsyncs the directory, which makes the index and segment
  // entries durable too; a dataset without metadata.json is not a dataset.
  SOI_RETURN_IF_ERROR(WriteMetadata(dir, metadata, w->files()));
  return w;
}

Result<std::unique_ptr<DatasetWriter>> DatasetWriter::OpenForAppend(
    const std::filesystem::path& dir, const WriterOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate().WithContext("writer options"));
  SOI_ASSIGN_OR_RETURN(auto reader, DatasetReader::Open(dir));
  if (reader->has_torn_tail()) {
    return FailedPrecondition(dir.string() + ": the index has a torn tail at byte " +
                              std::to_string(reader->torn_tail_offset()) +
                              "; trim it first (soi dataset check --repair)");
  }
  std::unique_ptr<DatasetWriter> w(new DatasetWriter(dir, options));
  SOI_ASSIGN_OR_RETURN(w->files_->index, io::Open(w->files(), w->files_->index_path, O_WRONLY));
  w->index_size_ = reader->index_size();
  uint32_t last = 0;
  for (const IndexEntry& e : reader->entries()) last = std::max(last, e.record.segment_id);
  SOI_RETURN_IF_ERROR(w->OpenSegment(last, false));
  w->appended_ = w->committed_ = reader->frame_count();
  // Records after the last commit record (appended, never committed, but intact) belong to the
  // block the next commit record closes.
  w->index_version_ = reader->index_version();
  for (const IndexEntry& e : reader->entries()) {
    if (e.index_offset >= reader->committed_end()) ++w->records_since_commit_;
  }
  return w;
}

Status DatasetWriter::Append(const FrameRecord& record, std::span<const uint8_t> jpeg) {
  if (closed_) return FailedPrecondition("dataset writer for " + dir_.string() + " is closed");
  if (!failed_.ok()) return failed_;
  if (jpeg.size() > UINT32_MAX) {
    return InvalidArgument("frame " + std::to_string(record.frame_number) + ": " +
                           std::to_string(jpeg.size()) + " bytes, at most 4 GiB - 1 per frame");
  }
  if (segment_size_ > 0 && segment_size_ + jpeg.size() > options_.segment_max_bytes) {
    // The full segment is made durable now, so a commit only needs the current one.
    if (Status st = files().DataSync(files_->segment.get(), files_->segment_path); !st.ok()) {
      return Fail(st);
    }
    SOI_RETURN_IF_ERROR(OpenSegment(segment_id_ + 1, true));
    dir_dirty_ = true;
  }
  FrameRecord r = record;
  r.segment_id = segment_id_;
  r.segment_offset = segment_size_;
  r.frame_length = static_cast<uint32_t>(jpeg.size());
  r.frame_crc32c = Crc32c(jpeg);
  buf_.clear();
  SOI_RETURN_IF_ERROR(EncodeRecord(r, buf_));

  Status st = files().Pwrite(files_->segment.get(), jpeg.data(), jpeg.size(), segment_size_,
                             files_->segment_path);
  if (!st.ok()) {
    // Roll back a partial frame so the segment ends where the index expects.
    if (!files().Truncate(files_->segment.get(), segment_size_, files_->segment_path).ok()) {
      return Fail(st);
    }
    return st.WithContext("frame " + std::to_string(r.frame_number) + " not appended");
  }
  st = files().Pwrite(files_->index.get(), buf_.data(), buf_.size(), index_size_,
                      files_->index_path);
  if (!st.ok()) {
    if (!files().Truncate(files_->index.get(), index_size_, files_->index_path).ok() ||
        !files().Truncate(files_->segment.get(), segment_size_, files_->segment_path).ok()) {
      return Fail(st);
    }
    return st.WithContext("frame " + std::to_string(r.frame_number) + " not appended");
  }
  segment_size_ += jpeg.size();
  index_size_ += buf_.size();
  ++appended_;
  ++records_since_commit_;
  last_record_ = std::move(r);

  const DurabilityPolicy& d = options_.durability;
  const bool by_count = d.every_frames > 0 && appended_ - committed_ >= d.every_frames;
  const bool by_time = d.every_interval.count() > 0 && Now() - last_commit_ >= d.every_interval;
  if (by_count || by_time) return Commit();
  return Status::Ok();
}

Status DatasetWriter::Commit() {
  if (closed_) return FailedPrecondition("dataset writer for " + dir_.string() + " is closed");
  if (!failed_.ok()) return failed_;
  if (appended_ == committed_ && !dir_dirty_) return Status::Ok();
  // Frame bytes before the records that point at them.
  if (Status st = files().DataSync(files_->segment.get(), files_->segment_path); !st.ok()) {
    return Fail(st);
  }
  if (dir_dirty_) {
    if (Status st = files().SyncDirectory(dir_); !st.ok()) return Fail(st);
    dir_dirty_ = false;
  }
  if (index_version_ >= 2 && records_since_commit_ > 0) {
    buf_.clear();
    EncodeCommitRecord(appended_, records_since_commit_, buf_);
    if (Status st = files().Pwrite(files_->index.get(), buf_.data(), buf_.size(), index_size_,
                                   files_->index_path);
        !st.ok()) {
      // Nothing was synced yet: roll back, and a later commit tries again.
      if (!files().Truncate(files_->index.get(), index_size_, files_->index_path).ok())
        return Fail(st);
      return st.WithContext("commit of frames up to " + std::to_string(appended_));
    }
    index_size_ += buf_.size();
    records_since_commit_ = 0;
  }
  if (Status st = files().DataSync(files_->index.get(), files_->index_path); !st.ok()) {
    return Fail(st);
  }
  committed_ = appended_;
  last_commit_ = Now();
  return Status::Ok();
}

Status DatasetWriter::Close() {
  if (closed_) return Status::Ok();
  Status st = failed_.ok() ? Commit() : failed_;
  files_->segment.reset();
  files_->index.reset();
  closed_ = true;
  return st;
}

}  // namespace soi::dataset
