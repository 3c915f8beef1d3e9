#include "file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>

namespace soi::dataset {
namespace {

// Retries a call that failed with EINTR.
template <typename F>
auto RetryEintr(F f) {
  decltype(f()) rc;
  do {
    rc = f();
  } while (rc < 0 && errno == EINTR);
  return rc;
}

class PosixLayer final : public FileLayer {
 public:
  Result<int> Open(const std::filesystem::path& path, int flags, unsigned mode) override {
    const int fd = RetryEintr([&] { return ::open(path.c_str(), flags | O_CLOEXEC, mode); });
    if (fd < 0) return ErrnoStatus("opening " + path.string(), errno);
    return fd;
  }
  void Close(int fd) override { ::close(fd); }
  Status Pwrite(int fd, const void* data, size_t size, uint64_t offset,
                const std::filesystem::path& path) override {
    const auto* p = static_cast<const uint8_t*>(data);
    while (size > 0) {
      const ssize_t w = ::pwrite(fd, p, size, static_cast<off_t>(offset));
      if (w < 0) {
        if (errno == EINTR) continue;
        return ErrnoStatus("writing " + path.string() + " at byte " + std::to_string(offset),
                           errno);
      }
      p += w;
      size -= static_cast<size_t>(w);
      offset += static_cast<uint64_t>(w);
    }
    return Status::Ok();
  }
  Status DataSync(int fd, const std::filesystem::path& path) override {
    if (RetryEintr([&] { return ::fdatasync(fd); }) != 0)
      return ErrnoStatus("fdatasync " + path.string(), errno);
    return Status::Ok();
  }
  Status FileSync(int fd, const std::filesystem::path& path) override {
    if (RetryEintr([&] { return ::fsync(fd); }) != 0)
      return ErrnoStatus("fsync " + path.string(), errno);
    return Status::Ok();
  }
  Status Truncate(int fd, uint64_t size, const std::filesystem::path& path) override {
    if (RetryEintr([&] { return ::ftruncate(fd, static_cast<off_t>(size)); }) != 0) {
      return ErrnoStatus("truncating " + path.string() + " to " + std::to_string(size) + " bytes",
                         errno);
    }
    return Status::Ok();
  }
  Result<uint64_t> FileSize(int fd, const std::filesystem::path& path) override {
    return io::FileSize(fd, path);
  }
  Status SyncDirectory(const std::filesystem::path& dir) override {
    SOI_ASSIGN_OR_RETURN(const int fd, Open(dir, O_RDONLY | O_DIRECTORY, 0));
    const int rc = RetryEintr([&] { return ::fsync(fd); });
    const int err = errno;
    ::close(fd);
    if (rc != 0) return ErrnoStatus("fsync of directory " + dir.string(), err);
    return Status::Ok();
  }
  Status Rename(const std::filesystem::path& from, const std::filesystem::path& to) override {
    if (::rename(from.c_str(), to.c_str()) != 0)
      return ErrnoStatus("renaming " + from.string() + " to " + to.string(), errno);
    return Status::Ok();
  }
  Status Remove(const std::filesystem::path& path) override {
    if (::unlink(path.c_str()) != 0) return ErrnoStatus("removing " + path.string(), errno);
    return Status::Ok();
  }
};

}  // namespace

FileLayer& PosixFileLayer() {
  static PosixLayer layer;
  return layer;
}

namespace io {

UniqueFd& UniqueFd::operator=(UniqueFd&& o) noexcept {
  if (this != &o) {
    reset();
    fd_ = o.fd_;
    layer_ = o.layer_;
    o.fd_ = -1;
  }
  return *this;
}

UniqueFd::~UniqueFd() {
  reset();
}

void UniqueFd::reset() {
  if (fd_ >= 0) {
    if (layer_ != nullptr) {
      layer_->Close(fd_);
    } else {
      ::close(fd_);
    }
  }
  fd_ = -1;
}

Result<UniqueFd> Open(FileLayer& layer, const std::filesystem::path& path, int flags,
                      unsigned mode) {
  SOI_ASSIGN_OR_RETURN(const int fd, layer.Open(path, flags, mode));
  return UniqueFd(fd, &layer);
}

Result<UniqueFd> OpenForReading(const std::filesystem::path& path) {
  const int fd = RetryEintr([&] { return ::open(path.c_str(), O_RDONLY | O_CLOEXEC); });
  if (fd < 0) return ErrnoStatus("opening " + path.string(), errno);
  return UniqueFd(fd, nullptr);
}

Status PreadAll(int fd, void* data, size_t size, uint64_t offset,
                const std::filesystem::path& path) {
  auto* p = static_cast<uint8_t*>(data);
  while (size > 0) {
    const ssize_t r = ::pread(fd, p, size, static_cast<off_t>(offset));
    if (r < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus("reading " + path.string() + " at byte " + std::to_string(offset), errno);
    }
    if (r == 0) {
      return Corrupt(path.string() + ": ends before byte " + std::to_string(offset + size) + " (" +
                     std::to_string(size) + " bytes missing at byte " + std::to_string(offset) +
                     ")");
    }
    p += r;
    size -= static_cast<size_t>(r);
    offset += static_cast<uint64_t>(r);
  }
  return Status::Ok();
}

Result<uint64_t> FileSize(int fd, const std::filesystem::path& path) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return ErrnoStatus("fstat " + path.string(), errno);
  return static_cast<uint64_t>(st.st_size);
}

Result<std::vector<uint8_t>> ReadWholeFile(const std::filesystem::path& path) {
  SOI_ASSIGN_OR_RETURN(UniqueFd fd, OpenForReading(path));
  SOI_ASSIGN_OR_RETURN(uint64_t size, FileSize(fd.get(), path));
  std::vector<uint8_t> bytes(size);
  SOI_RETURN_IF_ERROR(PreadAll(fd.get(), bytes.data(), bytes.size(), 0, path));
  return bytes;
}

std::filesystem::path TemporaryPathFor(const std::filesystem::path& path) {
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  return tmp;
}

Status WriteFileAtomic(FileLayer& layer, const std::filesystem::path& path,
                       const std::string& bytes) {
  const std::filesystem::path tmp = TemporaryPathFor(path);
  {
    SOI_ASSIGN_OR_RETURN(UniqueFd fd, Open(layer, tmp, O_WRONLY | O_CREAT | O_TRUNC));
    Status st = layer.Pwrite(fd.get(), bytes.data(), bytes.size(), 0, tmp);
    if (st.ok()) st = layer.FileSync(fd.get(), tmp);
    if (!st.ok()) {
      (void)layer.Remove(tmp);
      return st;
    }
  }
  if (Status st = layer.Rename(tmp, path); !st.ok()) {
    (void)layer.Remove(tmp);
    return st;
  }
  return layer.SyncDirectory(path.parent_path().empty() ? std::filesystem::path(".")
                                                        : path.parent_path());
}

}  // namespace io
}  // namespace soi::dataset
