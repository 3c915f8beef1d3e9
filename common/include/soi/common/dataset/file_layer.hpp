// FileLayer: every call that changes a dataset on disk (create, write, sync, truncate, rename,
// remove), behind one interface. The writer, the metadata and the repair go through it, so a
// test can fail any single call or cut the power just before it (hw_sim's PowerLossDisk) and
// check that nothing committed is lost. Reads go straight to POSIX: they change nothing.
//
// The calls mirror POSIX (file descriptors, byte offsets) and add the path to every error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>

#include "soi/common/core/status.hpp"

namespace soi::dataset {

class FileLayer {
 public:
  virtual ~FileLayer() = default;

  // open(2) with O_CLOEXEC added; `flags` are open's (O_WRONLY, O_CREAT, O_EXCL, O_TRUNC...).
  virtual Result<int> Open(const std::filesystem::path& path, int flags, unsigned mode) = 0;
  virtual void Close(int fd) = 0;
  // Writes all `size` bytes at `offset` (a short write continues; EINTR retried).
  virtual Status Pwrite(int fd, const void* data, size_t size, uint64_t offset,
                        const std::filesystem::path& path) = 0;
  virtual Status DataSync(int fd, const std::filesystem::path& path) = 0;  // fdatasync(2)
  virtual Status FileSync(int fd, const std::filesystem::path& path) = 0;  // fsync(2)
  virtual Status Truncate(int fd, uint64_t size, const std::filesystem::path& path) = 0;
  virtual Result<uint64_t> FileSize(int fd, const std::filesystem::path& path) = 0;
  // fsync of a directory: created, renamed and removed entries become durable.
  virtual Status SyncDirectory(const std::filesystem::path& dir) = 0;
  virtual Status Rename(const std::filesystem::path& from, const std::filesystem::path& to) = 0;
  virtual Status Remove(const std::filesystem::path& path) = 0;
};

// The real file system. Thread-safe (it holds no state).
FileLayer& PosixFileLayer();

}  // namespace soi::dataset
