// POSIX file helpers of the dataset component: an owning fd and calls that retry EINTR and turn
// errno into a Status naming the path. Private to common/src/dataset.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::dataset::io {

// Owns one file descriptor; move-only. Not thread-safe.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  UniqueFd(UniqueFd&& o) noexcept : fd_(o.release()) {}
  UniqueFd& operator=(UniqueFd&& o) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd();

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  int release() {
    const int f = fd_;
    fd_ = -1;
    return f;
  }
  void reset();

 private:
  int fd_ = -1;
};

Result<UniqueFd> Open(const std::filesystem::path& path, int flags, unsigned mode = 0644);
// Writes all bytes at the current position (a short write continues; EINTR retried).
Status WriteAll(int fd, const void* data, size_t size, const std::filesystem::path& path);
// Writes all bytes at `offset` (pwrite; a short write continues; EINTR retried).
Status PwriteAll(int fd, const void* data, size_t size, uint64_t offset,
                 const std::filesystem::path& path);
Status PreadAll(int fd, void* data, size_t size, uint64_t offset,
                const std::filesystem::path& path);
Status DataSync(int fd, const std::filesystem::path& path);
Status Truncate(int fd, uint64_t size, const std::filesystem::path& path);
// fsync of a directory, so that created, renamed or removed entries are durable.
Status SyncDirectory(const std::filesystem::path& dir);
Result<uint64_t> FileSize(int fd, const std::filesystem::path& path);
Result<std::vector<uint8_t>> ReadWholeFile(const std::filesystem::path& path);
// Writes `bytes` to `path` atomically: temp file in the same directory, fsync, rename, directory
// fsync. A crash leaves either the old file or the new one.
Status WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes);

}  // namespace soi::dataset::io
