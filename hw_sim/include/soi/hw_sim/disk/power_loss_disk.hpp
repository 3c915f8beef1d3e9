// PowerLossDisk: the cart's data disk with its failures, under the dataset writer's FileLayer.
// Every call that changes a file is an *operation*, numbered from 0; a plan can make one of
// them fail (EIO, ENOSPC...) or cut the power just before one. Files live on the real file
// system; the disk also keeps what each file and directory held at its last sync and every
// change since, so that ApplyPowerLoss() can leave the files as a disk could after the cut
// (after SQLite's crash tests): each write after its file's last sync is kept, dropped, torn
// (an arbitrary subset of its 512-byte sectors, the rest old bytes or zeros) or zeroed (the size
// grew, the bytes did not arrive); truncations are kept or dropped; directory changes since the
// directory's last sync (creations, renames, removals) survive as a prefix in order, as a
// metadata journal commits them.
//
// Not modelled: a sync that reports success without being durable (a lying disk), damage to
// bytes that were durable (bit rot), the parent directories of the tracked ones. Not thread-safe
// (the writer is bound to one thread).
#pragma once

#include <cerrno>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/dataset/file_layer.hpp"

namespace soi::sim {

struct DiskFaultPlan {
  // The power is cut just before this operation: it and every later one fail with EIO and do
  // nothing; ApplyPowerLoss() then chooses what survived.
  std::optional<uint64_t> cut_before;
  // This one operation fails with `fail_errno` and the disk goes on working. A failing write
  // leaves a prefix of its bytes behind, as a short write before the error would.
  std::optional<uint64_t> fail_at;
  int fail_errno = EIO;
  uint64_t seed = 1;  // what survives the cut, how writes tear, how long a failed write's prefix is

  static DiskFaultPlan CutBefore(uint64_t op, uint64_t seed) {
    DiskFaultPlan p;
    p.cut_before = op;
    p.seed = seed;
    return p;
  }
  static DiskFaultPlan FailAt(uint64_t op, int err, uint64_t seed) {
    DiskFaultPlan p;
    p.fail_at = op;
    p.fail_errno = err;
    p.seed = seed;
    return p;
  }
};

enum class DiskOp {
  kOpen,
  kWrite,
  kDataSync,
  kFileSync,
  kTruncate,
  kSyncDirectory,
  kRename,
  kRemove
};
const char* DiskOpName(DiskOp op);

struct DiskOpRecord {
  DiskOp op = DiskOp::kOpen;
  std::filesystem::path path;
  uint64_t offset = 0, size = 0;  // writes and truncations
  std::string ToString() const;   // "write index.bin 16+456"
};

// What ApplyPowerLoss() did to the pending changes.
struct PowerLossReport {
  int writes_kept = 0, writes_dropped = 0, writes_torn = 0, writes_zeroed = 0;
  int truncations_kept = 0, truncations_dropped = 0;
  int directory_changes_kept = 0, directory_changes_lost = 0;
  std::string ToString() const;
};

class PowerLossDisk final : public dataset::FileLayer {
 public:
  explicit PowerLossDisk(DiskFaultPlan plan = {});
  ~PowerLossDisk() override;
  PowerLossDisk(const PowerLossDisk&) = delete;
  PowerLossDisk& operator=(const PowerLossDisk&) = delete;

  Result<int> Open(const std::filesystem::path& path, int flags, unsigned mode) override;
  void Close(int fd) override;
  Status Pwrite(int fd, const void* data, size_t size, uint64_t offset,
                const std::filesystem::path& path) override;
  Status DataSync(int fd, const std::filesystem::path& path) override;
  Status FileSync(int fd, const std::filesystem::path& path) override;
  Status Truncate(int fd, uint64_t size, const std::filesystem::path& path) override;
  Result<uint64_t> FileSize(int fd, const std::filesystem::path& path) override;
  Status SyncDirectory(const std::filesystem::path& dir) override;
  Status Rename(const std::filesystem::path& from, const std::filesystem::path& to) override;
  Status Remove(const std::filesystem::path& path) override;

  // Operations so far (the next one's number), and each of them.
  uint64_t operations() const { return static_cast<uint64_t>(log_.size()); }
  const std::vector<DiskOpRecord>& log() const { return log_; }
  bool power_cut() const { return cut_; }

  // Cuts the power now if the plan has not, then rewrites the tracked files to one state a disk
  // could be in afterwards (chosen by the plan's seed). Every later call fails; files the disk
  // never touched are left alone.
  Result<PowerLossReport> ApplyPowerLoss();

 private:
  struct Inode;
  struct Directory;
  // Numbers the operation and says whether it may go ahead: an error when the power is cut or
  // the plan fails it here.
  Status Begin(DiskOp op, const std::filesystem::path& path, uint64_t offset = 0,
               uint64_t size = 0);
  Status Sync(DiskOp op, int fd, const std::filesystem::path& path);
  Directory& DirectoryOf(const std::filesystem::path& dir);
  Result<std::shared_ptr<Inode>> InodeAt(const std::filesystem::path& path);
  // The inode an open fd refers to; `path` names it in the error for an fd opened elsewhere.
  Result<std::shared_ptr<Inode>> InodeOf(int fd, const std::filesystem::path& path) const;

  DiskFaultPlan plan_;
  bool cut_ = false;
  bool applied_ = false;
  std::vector<DiskOpRecord> log_;
  std::map<std::filesystem::path, std::unique_ptr<Directory>> dirs_;
  std::map<int, std::shared_ptr<Inode>> fds_;
};

}  // namespace soi::sim
