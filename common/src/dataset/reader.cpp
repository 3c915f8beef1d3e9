#include "soi/common/dataset/reader.hpp"

#include <fcntl.h>

#include <algorithm>
#include <map>

#include "file_io.hpp"
#include "soi/common/dataset/crc32c.hpp"

namespace soi::dataset {

struct DatasetReader::Segments {
  std::map<uint32_t, io::UniqueFd> fds;
};

DatasetReader::DatasetReader() : fds_(std::make_unique<Segments>()) {}
DatasetReader::~DatasetReader() = default;

namespace {

std::string FrameName(const IndexEntry& e) {
  return "frame " + std::to_string(e.record.frame_number) + " (record " +
         std::to_string(e.record_number) + ", segment " + SegmentFileName(e.record.segment_id) +
         " bytes " + std::to_string(e.record.segment_offset) + ".." +
         std::to_string(e.record.segment_offset + e.record.frame_length) + ")";
}

}  // namespace

Result<std::unique_ptr<DatasetReader>> DatasetReader::Open(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return NotFound(dir.string() + ": no such dataset directory");
  }
  std::unique_ptr<DatasetReader> r(new DatasetReader());
  r->dir_ = dir;
  SOI_ASSIGN_OR_RETURN(r->metadata_, ReadMetadata(dir));
  const std::filesystem::path index_path = dir / kIndexFileName;
  SOI_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, io::ReadWholeFile(index_path));
  auto scan_or = ParseIndex(bytes);
  if (!scan_or.ok()) return scan_or.status().WithContext(index_path.string());
  IndexScan scan = std::move(scan_or).value();
  r->index_size_ = scan.index_size;
  r->torn_tail_offset_ = scan.torn_tail_offset;
  r->index_version_ = scan.index_version;
  r->committed_end_ = scan.committed_end;

  // Open each referenced segment once and learn its size.
  std::map<uint32_t, SegmentInfo> segs;
  for (const IndexEntry& e : scan.entries) {
    const uint32_t id = e.record.segment_id;
    if (segs.count(id) != 0) continue;
    SegmentInfo info;
    info.id = id;
    auto fd = io::OpenForReading(dir / SegmentFileName(id));
    if (fd.ok()) {
      auto size = io::FileSize(fd->get(), dir / SegmentFileName(id));
      if (!size.ok()) return size.status();
      info.present = true;
      info.file_size = *size;
      r->fds_->fds.emplace(id, std::move(fd).value());
    } else if (fd.status().code() != StatusCode::kNotFound) {
      return fd.status();
    }
    segs.emplace(id, info);
  }
  auto bytes_present = [&segs](const IndexEntry& e) {
    const SegmentInfo& s = segs.at(e.record.segment_id);
    return s.present && e.record.segment_offset + e.record.frame_length <= s.file_size;
  };
  auto missing_message = [&segs](const IndexEntry& e) {
    const SegmentInfo& s = segs.at(e.record.segment_id);
    return FrameName(e) + ": " +
           (s.present ? "segment has only " + std::to_string(s.file_size) + " bytes"
                      : std::string("segment file is missing"));
  };

  // Records whose frame bytes never reached the segment are torn tail too when they were never
  // committed: version 2, from the first such record after the last commit on (everything after
  // it goes with it); version 1, a run of them at the end.
  std::vector<Issue> tail;
  auto tail_issue = [&](const IndexEntry& e) {
    Issue is;
    is.kind = IssueKind::kTornTail;
    is.record_number = e.record_number;
    is.record_offset = e.index_offset;
    is.byte_offset = e.index_offset;
    is.byte_length = scan.index_size - e.index_offset;
    is.field = "frame bytes";
    is.message = "torn tail at byte " + std::to_string(e.index_offset) +
                 " of the index: " + missing_message(e);
    return is;
  };
  size_t keep = scan.entries.size();
  if (scan.index_version >= 2) {
    for (size_t k = 0; k < scan.entries.size(); ++k) {
      const IndexEntry& e = scan.entries[k];
      if (e.index_offset < scan.committed_end || bytes_present(e)) continue;
      Issue is = tail_issue(e);
      const size_t later = scan.entries.size() - k - 1;
      if (later > 0) {
        is.message +=
            "; " + std::to_string(later) + " records after it were never committed and go with it";
      }
      // Parse issues past it (a torn record after it) are part of this tail now.
      std::erase_if(scan.issues,
                    [&e](const Issue& x) { return x.record_offset >= e.index_offset; });
      tail.push_back(std::move(is));
      r->torn_tail_offset_ = e.index_offset;
      keep = k;
      break;
    }
  } else {
    while (keep > 0 && !bytes_present(scan.entries[keep - 1])) {
      const IndexEntry& e = scan.entries[keep - 1];
      bool damage_after = false;
      for (const Issue& is : scan.issues) {
        if (is.kind != IssueKind::kTornTail && is.record_offset > e.index_offset)
          damage_after = true;
      }
      if (damage_after) break;
      tail.insert(tail.begin(), tail_issue(e));
      r->torn_tail_offset_ = e.index_offset;
      --keep;
    }
  }
  scan.entries.resize(keep);

  // Issues in index order: parse issues, missing frames in the middle, then the tail.
  r->issues_ = std::move(scan.issues);
  r->entries_.reserve(scan.entries.size());
  for (IndexEntry& e : scan.entries) {
    if (!bytes_present(e)) {
      Issue is;
      is.kind = IssueKind::kMissingFrame;
      is.record_number = e.record_number;
      is.record_offset = e.index_offset;
      is.byte_offset = e.record.segment_offset;
      is.byte_length = e.record.frame_length;
      is.field = "frame bytes";
      is.message = missing_message(e);
      r->issues_.push_back(std::move(is));
      continue;
    }
    SegmentInfo& s = segs.at(e.record.segment_id);
    s.referenced_bytes += e.record.frame_length;
    ++s.frames;
    r->entries_.push_back(std::move(e));
  }
  r->issues_.insert(r->issues_.end(), tail.begin(), tail.end());
  std::stable_sort(r->issues_.begin(), r->issues_.end(), [](const Issue& a, const Issue& b) {
    return a.record_offset < b.record_offset;
  });
  for (auto& [id, info] : segs) r->segments_.push_back(info);
  return r;
}

Result<std::vector<uint8_t>> DatasetReader::ReadFrame(size_t k) const {
  if (k >= entries_.size()) {
    return InvalidArgument("frame index " + std::to_string(k) + " out of range (dataset has " +
                           std::to_string(entries_.size()) + " frames)");
  }
  const IndexEntry& e = entries_[k];
  const auto it = fds_->fds.find(e.record.segment_id);
  if (it == fds_->fds.end()) return Internal(FrameName(e) + ": segment not open");
  std::vector<uint8_t> bytes(e.record.frame_length);
  SOI_RETURN_IF_ERROR(io::PreadAll(it->second.get(), bytes.data(), bytes.size(),
                                   e.record.segment_offset,
                                   dir_ / SegmentFileName(e.record.segment_id)));
  const uint32_t crc = Crc32c(bytes);
  if (crc != e.record.frame_crc32c) {
    char buf[64];
    if (std::snprintf(buf, sizeof(buf), ": CRC32C is %08x, the record says %08x", crc,
                      e.record.frame_crc32c) < 0) {
      buf[0] = '\0';
    }
    return Corrupt(FrameName(e) + buf);
  }
  return bytes;
}

bool CheckReport::has_corruption() const {
  return std::any_of(issues.begin(), issues.end(),
                     [](const Issue& is) { return is.kind != IssueKind::kTornTail; });
}

Result<CheckReport> CheckDataset(const std::filesystem::path& dir, const ProgressFn& progress) {
  SOI_ASSIGN_OR_RETURN(auto reader, DatasetReader::Open(dir));
  CheckReport rep;
  rep.index_size = reader->index_size();
  rep.torn_tail_offset = reader->torn_tail_offset();
  rep.issues = reader->issues();
  const size_t n = reader->frame_count();
  std::vector<bool> bad(n, false);
  std::vector<Issue> frame_issues;
  for (size_t k = 0; k < n; ++k) {
    auto frame = reader->ReadFrame(k);
    ++rep.frames_checked;
    rep.frame_bytes_checked += reader->record(k).frame_length;
    if (frame.ok()) {
      ++rep.frames_ok;
    } else {
      const IndexEntry& e = reader->entries()[k];
      bad[k] = true;
      Issue is;
      is.kind = IssueKind::kCorruptFrame;
      is.record_number = e.record_number;
      is.record_offset = e.index_offset;
      is.byte_offset = e.record.segment_offset;
      is.byte_length = e.record.frame_length;
      is.field = "frame bytes";
      is.message = frame.status().message();
      frame_issues.push_back(std::move(is));
    }
    if (progress && ((k + 1) % 64 == 0 || k + 1 == n)) progress(k + 1, n);
  }
  // Failing frames that were never committed are the torn tail: version 2, from the first one
  // after the last commit on; version 1, a run at the very end, after every index issue.
  size_t tail = n;
  if (reader->index_version() >= 2) {
    for (size_t k = 0; k < n && tail == n; ++k) {
      if (bad[k] && reader->entries()[k].index_offset >= reader->committed_end()) tail = k;
    }
  } else {
    while (tail > 0 && bad[tail - 1]) {
      const uint64_t off = reader->entries()[tail - 1].index_offset;
      const bool damage_after =
          std::any_of(rep.issues.begin(), rep.issues.end(), [off](const Issue& is) {
            return is.kind != IssueKind::kTornTail && is.record_offset > off;
          });
      if (damage_after) break;
      --tail;
    }
  }
  for (Issue& is : frame_issues) {
    if (tail < n && is.record_offset >= reader->entries()[tail].index_offset) {
      is.kind = IssueKind::kTornTail;
      is.byte_length = rep.index_size - is.record_offset;
      is.message =
          "torn tail at byte " + std::to_string(is.record_offset) + " of the index: " + is.message;
    }
    rep.issues.push_back(std::move(is));
  }
  if (tail < n) rep.torn_tail_offset = reader->entries()[tail].index_offset;
  std::stable_sort(rep.issues.begin(), rep.issues.end(), [](const Issue& a, const Issue& b) {
    return a.record_offset < b.record_offset;
  });
  // Records count: every good or damaged record the index holds.
  rep.records_seen = n;
  for (const Issue& is : rep.issues) {
    if (is.kind == IssueKind::kCorruptRecord || is.kind == IssueKind::kMissingFrame) {
      ++rep.records_seen;
    }
  }
  return rep;
}

Result<RepairReport> RepairDataset(const std::filesystem::path& dir, const ProgressFn& progress,
                                   FileLayer& files) {
  RepairReport rep;
  SOI_ASSIGN_OR_RETURN(rep.before, CheckDataset(dir, progress));
  SOI_ASSIGN_OR_RETURN(auto reader, DatasetReader::Open(dir));
  const uint64_t cut = rep.before.torn_tail_offset;
  for (const Issue& is : rep.before.issues) {
    // Whole records dropped because their frames never became durable.
    if (is.kind == IssueKind::kTornTail && is.field == "frame bytes") ++rep.records_trimmed;
  }

  // What stays: good records before the cut.
  uint32_t last_segment = 0;
  std::map<uint32_t, uint64_t> seg_end;
  for (const IndexEntry& e : reader->entries()) {
    if (e.index_offset >= cut) continue;
    last_segment = std::max(last_segment, e.record.segment_id);
    uint64_t& end = seg_end[e.record.segment_id];
    end = std::max(end, e.record.segment_offset + e.record.frame_length);
  }

  const std::filesystem::path index_path = dir / kIndexFileName;
  SOI_ASSIGN_OR_RETURN(io::UniqueFd index, io::Open(files, index_path, O_WRONLY));
  // Only what changed is synced: repair of a clean dataset writes nothing.
  if (cut < rep.before.index_size) {
    SOI_RETURN_IF_ERROR(files.Truncate(index.get(), cut, index_path));
    rep.index_bytes_trimmed = rep.before.index_size - cut;
    SOI_RETURN_IF_ERROR(files.DataSync(index.get(), index_path));
  }

  // The last segment keeps only referenced bytes; later segments hold nothing committed.
  const std::filesystem::path seg_path = dir / SegmentFileName(last_segment);
  if (std::filesystem::exists(seg_path)) {
    SOI_ASSIGN_OR_RETURN(io::UniqueFd seg, io::Open(files, seg_path, O_WRONLY));
    SOI_ASSIGN_OR_RETURN(uint64_t size, files.FileSize(seg.get(), seg_path));
    const uint64_t keep = seg_end[last_segment];
    if (size > keep) {
      SOI_RETURN_IF_ERROR(files.Truncate(seg.get(), keep, seg_path));
      rep.segment_bytes_trimmed += size - keep;
      SOI_RETURN_IF_ERROR(files.DataSync(seg.get(), seg_path));
    }
  }
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    unsigned id = 0;
    char tail = 0;
    if (std::sscanf(name.c_str(), "segment-%6u.bi%c", &id, &tail) == 2 && tail == 'n' &&
        name == SegmentFileName(id) && id > last_segment) {
      SOI_RETURN_IF_ERROR(files.Remove(entry.path()));
      rep.segments_removed.push_back(id);
    }
  }
  if (ec) return IoError("listing " + dir.string() + ": " + ec.message());
  std::sort(rep.segments_removed.begin(), rep.segments_removed.end());
  if (!rep.segments_removed.empty()) SOI_RETURN_IF_ERROR(files.SyncDirectory(dir));
  return rep;
}

}  // namespace soi::dataset
