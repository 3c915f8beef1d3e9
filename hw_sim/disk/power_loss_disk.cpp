#include "soi/hw_sim/disk/power_loss_disk.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <random>
#include <set>

namespace soi::sim {
namespace fs = std::filesystem;

namespace {

constexpr uint64_t kSector = 512;

fs::path Normal(const fs::path& p) {
  return fs::absolute(p).lexically_normal();
}

Status PowerCut(const DiskOpRecord& r) {
  return Status(StatusCode::kIoError, r.ToString() +
                                          ": input/output error (the disk lost power) [errno " +
                                          std::to_string(EIO) + "]");
}

Result<std::vector<uint8_t>> ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("reading " + path.string() + ": cannot open it");
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

Status WriteAll(const fs::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return IoError("writing " + path.string() + " after the power loss");
  return Status::Ok();
}

}  // namespace

const char* DiskOpName(DiskOp op) {
  switch (op) {
    case DiskOp::kOpen: return "open";
    case DiskOp::kWrite: return "write";
    case DiskOp::kDataSync: return "fdatasync";
    case DiskOp::kFileSync: return "fsync";
    case DiskOp::kTruncate: return "truncate";
    case DiskOp::kSyncDirectory: return "fsync of directory";
    case DiskOp::kRename: return "rename";
    case DiskOp::kRemove: return "remove";
  }
  return "?";
}

std::string DiskOpRecord::ToString() const {
  std::string s = std::string(DiskOpName(op)) + " " + path.filename().string();
  if (op == DiskOp::kWrite) s += fmt::format(" {}+{}", offset, size);
  if (op == DiskOp::kTruncate) s += fmt::format(" to {}", size);
  return s;
}

std::string PowerLossReport::ToString() const {
  return fmt::format(
      "writes kept {}, dropped {}, torn {}, zeroed {}; truncations kept {}, dropped {}; "
      "directory changes kept {}, lost {}",
      writes_kept, writes_dropped, writes_torn, writes_zeroed, truncations_kept,
      truncations_dropped, directory_changes_kept, directory_changes_lost);
}

// One file's contents: what it held at its last sync, what it holds now (the real file) and the
// changes between, in order.
struct PowerLossDisk::Inode {
  struct Change {
    bool truncate = false;
    uint64_t offset = 0;  // write: where; truncate: the new size
    std::vector<uint8_t> bytes;
  };
  std::vector<uint8_t> durable, current;
  std::vector<Change> pending;

  void Apply(Change c) {
    if (c.truncate) {
      current.resize(c.offset);
    } else {
      if (current.size() < c.offset + c.bytes.size()) current.resize(c.offset + c.bytes.size());
      std::copy(c.bytes.begin(), c.bytes.end(), current.begin() + static_cast<long>(c.offset));
    }
    pending.push_back(std::move(c));
  }
};

// A directory's entries at its last sync and now, and the changes between (a journal).
struct PowerLossDisk::Directory {
  struct Change {
    std::string name, to;  // remove `name`, or link `name` (to empty) / rename `name` to `to`
    std::shared_ptr<Inode> inode;
    bool remove = false;
  };
  std::map<std::string, std::shared_ptr<Inode>> durable, current;
  std::vector<Change> pending;

  // A change made now: applied to the entries, kept for the power loss to replay.
  void Journal(Change c) {
    Replay(current, c);
    pending.push_back(std::move(c));
  }

  static void Replay(std::map<std::string, std::shared_ptr<Inode>>& m, const Change& c) {
    if (c.remove) {
      m.erase(c.name);
    } else if (c.to.empty()) {
      m[c.name] = c.inode;
    } else {
      m.erase(c.name);
      m[c.to] = c.inode;
    }
  }
};

PowerLossDisk::PowerLossDisk(DiskFaultPlan plan) : plan_(plan) {}
PowerLossDisk::~PowerLossDisk() {
  for (const auto& [fd, inode] : fds_) ::close(fd);
}

Status PowerLossDisk::Begin(DiskOp op, const fs::path& path, uint64_t offset, uint64_t size) {
  const uint64_t number = log_.size();
  log_.push_back({op, path, offset, size});
  if (plan_.cut_before && number >= *plan_.cut_before) cut_ = true;
  if (cut_ || applied_) return PowerCut(log_.back());
  if (plan_.fail_at && number == *plan_.fail_at) {
    return ErrnoStatus(
        log_.back().ToString() + " (injected fault, operation " + std::to_string(number) + ")",
        plan_.fail_errno);
  }
  return Status::Ok();
}

PowerLossDisk::Directory& PowerLossDisk::DirectoryOf(const fs::path& dir) {
  auto& d = dirs_[dir];
  if (!d) d = std::make_unique<Directory>();
  return *d;
}

// The inode behind an existing name; a file the disk has not seen yet counts as durable as it is.
Result<std::shared_ptr<PowerLossDisk::Inode>> PowerLossDisk::InodeAt(const fs::path& path) {
  Directory& d = DirectoryOf(path.parent_path());
  const std::string name = path.filename().string();
  if (auto it = d.current.find(name); it != d.current.end()) return it->second;
  auto inode = std::make_shared<Inode>();
  SOI_ASSIGN_OR_RETURN(inode->current, ReadAll(path));
  inode->durable = inode->current;
  d.current[name] = d.durable[name] = inode;
  return inode;
}

Result<std::shared_ptr<PowerLossDisk::Inode>> PowerLossDisk::InodeOf(int fd,
                                                                     const fs::path& path) const {
  auto it = fds_.find(fd);
  if (it == fds_.end()) return InvalidArgument(path.string() + ": not opened through this disk");
  return it->second;
}

Result<int> PowerLossDisk::Open(const fs::path& path_in, int flags, unsigned mode) {
  const fs::path path = Normal(path_in);
  SOI_RETURN_IF_ERROR(Begin(DiskOp::kOpen, path));
  std::error_code ec;
  const bool existed = fs::exists(path, ec);
  SOI_ASSIGN_OR_RETURN(const int fd, dataset::PosixFileLayer().Open(path, flags, mode));
  std::shared_ptr<Inode> inode;
  if (existed) {
    auto found = InodeAt(path);
    if (!found.ok()) {
      ::close(fd);
      return found.status();
    }
    inode = *found;
    if ((flags & O_TRUNC) != 0 && !inode->current.empty())
      inode->Apply({.truncate = true, .offset = 0, .bytes = {}});
  } else {
    inode = std::make_shared<Inode>();
    DirectoryOf(path.parent_path())
        .Journal({.name = path.filename().string(), .to = {}, .inode = inode});
  }
  fds_[fd] = inode;
  return fd;
}

void PowerLossDisk::Close(int fd) {
  fds_.erase(fd);
  ::close(fd);
}

Status PowerLossDisk::Pwrite(int fd, const void* data, size_t size, uint64_t offset,
                             const fs::path& path) {
  const Status begin = Begin(DiskOp::kWrite, Normal(path), offset, size);
  size_t written = size;
  if (!begin.ok()) {
    if (cut_ || applied_ || size == 0) return begin;
    // An injected failure: a prefix arrives first, as with a short write before ENOSPC.
    written = static_cast<size_t>(std::mt19937_64(plan_.seed + log_.size())() % size);
  }
  SOI_ASSIGN_OR_RETURN(const std::shared_ptr<Inode> inode, InodeOf(fd, path));
  if (written > 0) {
    SOI_RETURN_IF_ERROR(dataset::PosixFileLayer().Pwrite(fd, data, written, offset, path));
    const auto* p = static_cast<const uint8_t*>(data);
    inode->Apply({.truncate = false, .offset = offset, .bytes = {p, p + written}});
  }
  return begin;
}

// fdatasync and fsync alike: the file's contents become durable (not its directory entry).
Status PowerLossDisk::Sync(DiskOp op, int fd, const fs::path& path) {
  SOI_RETURN_IF_ERROR(Begin(op, Normal(path)));
  // The real sync is not needed: durability here is the model's.
  SOI_ASSIGN_OR_RETURN(const std::shared_ptr<Inode> inode, InodeOf(fd, path));
  inode->durable = inode->current;
  inode->pending.clear();
  return Status::Ok();
}

Status PowerLossDisk::DataSync(int fd, const fs::path& path) {
  return Sync(DiskOp::kDataSync, fd, path);
}

Status PowerLossDisk::FileSync(int fd, const fs::path& path) {
  return Sync(DiskOp::kFileSync, fd, path);
}

Status PowerLossDisk::Truncate(int fd, uint64_t size, const fs::path& path) {
  SOI_RETURN_IF_ERROR(Begin(DiskOp::kTruncate, Normal(path), 0, size));
  SOI_ASSIGN_OR_RETURN(const std::shared_ptr<Inode> inode, InodeOf(fd, path));
  SOI_RETURN_IF_ERROR(dataset::PosixFileLayer().Truncate(fd, size, path));
  inode->Apply({.truncate = true, .offset = size, .bytes = {}});
  return Status::Ok();
}

Result<uint64_t> PowerLossDisk::FileSize(int fd, const fs::path& path) {
  if (cut_ || applied_) return PowerCut({DiskOp::kOpen, path, 0, 0});
  return dataset::PosixFileLayer().FileSize(fd, path);
}

Status PowerLossDisk::SyncDirectory(const fs::path& dir_in) {
  const fs::path dir = Normal(dir_in);
  SOI_RETURN_IF_ERROR(Begin(DiskOp::kSyncDirectory, dir));
  Directory& d = DirectoryOf(dir);
  d.durable = d.current;
  d.pending.clear();
  return Status::Ok();
}

Status PowerLossDisk::Rename(const fs::path& from_in, const fs::path& to_in) {
  const fs::path from = Normal(from_in), to = Normal(to_in);
  SOI_RETURN_IF_ERROR(Begin(DiskOp::kRename, from));
  if (from.parent_path() != to.parent_path()) {
    return Unsupported("rename from " + from.string() + " to another directory (" + to.string() +
                       ")");
  }
  SOI_ASSIGN_OR_RETURN(std::shared_ptr<Inode> inode, InodeAt(from));
  if (fs::exists(to)) SOI_RETURN_IF_ERROR(InodeAt(to).status());  // its old contents may return
  SOI_RETURN_IF_ERROR(dataset::PosixFileLayer().Rename(from, to));
  DirectoryOf(from.parent_path())
      .Journal({.name = from.filename().string(), .to = to.filename().string(), .inode = inode});
  return Status::Ok();
}

Status PowerLossDisk::Remove(const fs::path& path_in) {
  const fs::path path = Normal(path_in);
  SOI_RETURN_IF_ERROR(Begin(DiskOp::kRemove, path));
  SOI_ASSIGN_OR_RETURN(std::shared_ptr<Inode> inode, InodeAt(path));
  SOI_RETURN_IF_ERROR(dataset::PosixFileLayer().Remove(path));
  DirectoryOf(path.parent_path())
      .Journal({.name = path.filename().string(), .to = {}, .inode = inode, .remove = true});
  return Status::Ok();
}

Result<PowerLossReport> PowerLossDisk::ApplyPowerLoss() {
  if (applied_) return FailedPrecondition("the power loss was already applied");
  cut_ = applied_ = true;
  for (const auto& [fd, inode] : fds_) ::close(fd);
  fds_.clear();
  std::mt19937_64 rng(plan_.seed * 0x9E3779B97F4A7C15ull + 0x5851F42D4C957F2Dull);
  PowerLossReport rep;

  // Each inode's contents after the cut, decided once (two names may share one inode).
  std::map<const Inode*, std::vector<uint8_t>> after;
  auto contents = [&](const std::shared_ptr<Inode>& inode) -> const std::vector<uint8_t>& {
    auto [it, fresh] = after.try_emplace(inode.get());
    if (!fresh) return it->second;
    std::vector<uint8_t> bytes = inode->durable;
    for (const Inode::Change& c : inode->pending) {
      const uint64_t fate = rng() % 100;
      if (c.truncate) {
        if (fate < 50) {
          bytes.resize(c.offset);
          ++rep.truncations_kept;
        } else {
          ++rep.truncations_dropped;
        }
        continue;
      }
      const uint64_t end = c.offset + c.bytes.size();
      // The write's bytes [a, b) (file offsets) reach the disk.
      auto arrive = [&](uint64_t a, uint64_t b) {
        std::copy(c.bytes.begin() + static_cast<long>(a - c.offset),
                  c.bytes.begin() + static_cast<long>(b - c.offset),
                  bytes.begin() + static_cast<long>(a));
      };
      if (fate >= 35 && fate < 60) {  // dropped
        ++rep.writes_dropped;
        continue;
      }
      // Kept, torn or zeroed: the size grew to cover the write.
      if (bytes.size() < end) bytes.resize(end);
      if (fate < 35) {  // kept
        arrive(c.offset, end);
        ++rep.writes_kept;
      } else if (fate < 85) {  // torn: each sector on its own
        for (uint64_t s = c.offset / kSector * kSector; s < end; s += kSector) {
          if (rng() % 2 != 0) arrive(std::max(s, c.offset), std::min(s + kSector, end));
        }
        ++rep.writes_torn;
      } else {  // zeroed: the data did not arrive
        ++rep.writes_zeroed;
      }
    }
    it->second = std::move(bytes);
    return it->second;
  };

  for (auto& [dir, d] : dirs_) {
    std::map<std::string, std::shared_ptr<Inode>> entries = d->durable;
    const size_t keep = d->pending.empty() ? 0 : rng() % (d->pending.size() + 1);
    for (size_t k = 0; k < d->pending.size(); ++k) {
      if (k < keep) {
        Directory::Replay(entries, d->pending[k]);
        ++rep.directory_changes_kept;
      } else {
        ++rep.directory_changes_lost;
      }
    }
    std::set<std::string> names;
    for (const auto& [n, i] : d->current) names.insert(n);
    for (const auto& [n, i] : d->durable) names.insert(n);
    for (const auto& [n, i] : entries) names.insert(n);
    for (const std::string& n : names) {
      std::error_code ec;
      fs::remove(dir / n, ec);
      if (ec) return IoError("removing " + (dir / n).string() + ": " + ec.message());
      if (auto it = entries.find(n); it != entries.end())
        SOI_RETURN_IF_ERROR(WriteAll(dir / n, contents(it->second)));
    }
  }
  return rep;
}

}  // namespace soi::sim
