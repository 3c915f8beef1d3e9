// POSIX file helpers of the dataset component: an owning fd, reads that retry EINTR and turn
// errno into a Status naming the path, and the atomic file write on top of a FileLayer. Private
// to common/src/dataset.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/dataset/file_layer.hpp"

namespace soi::dataset::io {

// Owns one file descriptor, closed through the layer that opened it; move-only. Not thread-safe.
class UniqueFd {
 public:
  UniqueFd() = default;
  UniqueFd(int fd, FileLayer* layer) : fd_(fd), layer_(layer) {}
  UniqueFd(UniqueFd&& o) noexcept : fd_(o.fd_), layer_(o.layer_) { o.fd_ = -1; }
  UniqueFd& operator=(UniqueFd&& o) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd();

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  void reset();

 private:
  int fd_ = -1;
  FileLayer* layer_ = nullptr;
};

// Opens through `layer` (the fd closes through it too).
Result<UniqueFd> Open(FileLayer& layer, const std::filesystem::path& path, int flags,
                      unsigned mode = 0644);
// Opens for reading, straight through POSIX.
Result<UniqueFd> OpenForReading(const std::filesystem::path& path);
Status PreadAll(int fd, void* data, size_t size, uint64_t offset,
                const std::filesystem::path& path);
Result<uint64_t> FileSize(int fd, const std::filesystem::path& path);
Result<std::vector<uint8_t>> ReadWholeFile(const std::filesystem::path& path);
// The temporary file WriteFileAtomic writes `path` through (same directory, ".tmp" added).
std::filesystem::path TemporaryPathFor(const std::filesystem::path& path);
// Writes `bytes` to `path` atomically: temp file in the same directory, fsync, rename, directory
// fsync. A crash leaves either the old file or the new one.
Status WriteFileAtomic(FileLayer& layer, const std::filesystem::path& path,
                       const std::string& bytes);

}  // namespace soi::dataset::io
