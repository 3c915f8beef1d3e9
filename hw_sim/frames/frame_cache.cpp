#include "soi/hw_sim/frames/frame_cache.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <string>
#include <utility>

namespace soi::sim {

Result<FrameCache> FrameCache::Create(std::size_t count, std::size_t frame_bytes,
                                      std::size_t memory_budget,
                                      const std::optional<std::filesystem::path>& dir) {
  if (count == 0 || frame_bytes == 0) return InvalidArgument("frame cache: no frames to hold");
  if (frame_bytes > SIZE_MAX / count) return InvalidArgument("frame cache: size overflows");
  const std::size_t bytes = count * frame_bytes;
  const auto mib = [](std::size_t b) { return std::to_string((b + (1u << 20) - 1) >> 20); };
  FrameCache c;
  c.count_ = count;
  c.frame_bytes_ = frame_bytes;
  if (!dir) {
    if (bytes > memory_budget) {
      return InvalidArgument("render-ahead: " + std::to_string(count) + " frames need " +
                             mib(bytes) + " MiB, over the memory budget of " + mib(memory_budget) +
                             " MiB (raise --render-ahead-memory-mb, or give --render-ahead-dir "
                             "for a file-backed cache)");
    }
    void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) return ErrnoStatus("render-ahead: mapping " + mib(bytes) + " MiB", errno);
    c.data_ = static_cast<std::uint8_t*>(p);
    c.mapped_ = bytes;
    return c;
  }
  // O_TMPFILE: an unnamed file in `dir`, gone when the mapping and descriptor are.
  const int fd = ::open(dir->c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd < 0) return ErrnoStatus("render-ahead dir '" + dir->string() + "'", errno);
  if (::ftruncate(fd, static_cast<off_t>(bytes)) != 0) {
    const int e = errno;
    ::close(fd);
    return ErrnoStatus("render-ahead dir '" + dir->string() + "': sizing " + mib(bytes) + " MiB",
                       e);
  }
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  const int e = errno;
  ::close(fd);  // the mapping keeps the file
  if (p == MAP_FAILED) {
    return ErrnoStatus("render-ahead dir '" + dir->string() + "': mapping " + mib(bytes) + " MiB",
                       e);
  }
  c.data_ = static_cast<std::uint8_t*>(p);
  c.mapped_ = bytes;
  c.file_backed_ = true;
  return c;
}

FrameCache::~FrameCache() {
  Unmap();
}

FrameCache::FrameCache(FrameCache&& o) noexcept
    : data_(std::exchange(o.data_, nullptr)),
      count_(std::exchange(o.count_, 0)),
      frame_bytes_(std::exchange(o.frame_bytes_, 0)),
      mapped_(std::exchange(o.mapped_, 0)),
      file_backed_(o.file_backed_) {}

FrameCache& FrameCache::operator=(FrameCache&& o) noexcept {
  if (this != &o) {
    Unmap();
    data_ = std::exchange(o.data_, nullptr);
    count_ = std::exchange(o.count_, 0);
    frame_bytes_ = std::exchange(o.frame_bytes_, 0);
    mapped_ = std::exchange(o.mapped_, 0);
    file_backed_ = o.file_backed_;
  }
  return *this;
}

void FrameCache::Unmap() {
  if (data_ != nullptr) ::munmap(data_, mapped_);
  data_ = nullptr;
  mapped_ = 0;
}

}  // namespace soi::sim
