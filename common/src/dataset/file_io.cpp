#include "file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>

namespace soi::dataset::io {

UniqueFd& UniqueFd::operator=(UniqueFd&& o) noexcept {
  if (this != &o) {
    reset();
    fd_ = o.release();
  }
  return *this;
}

UniqueFd::~UniqueFd() {
  reset();
}

void UniqueFd::reset() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

Result<UniqueFd> Open(const std::filesystem::path& path, int flags, unsigned mode) {
  int fd = -1;
  do {
    fd = ::open(path.c_str(), flags | O_CLOEXEC, mode);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) return ErrnoStatus("opening " + path.string(), errno);
  return UniqueFd(fd);
}

Status WriteAll(int fd, const void* data, size_t size, const std::filesystem::path& path) {
  const auto* p = static_cast<const uint8_t*>(data);
  while (size > 0) {
    const ssize_t w = ::write(fd, p, size);
    if (w < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus("writing " + path.string(), errno);
    }
    p += w;
    size -= static_cast<size_t>(w);
  }
  return Status::Ok();
}

Status PwriteAll(int fd, const void* data, size_t size, uint64_t offset,
                 const std::filesystem::path& path) {
  const auto* p = static_cast<const uint8_t*>(data);
  while (size > 0) {
    const ssize_t w = ::pwrite(fd, p, size, static_cast<off_t>(offset));
    if (w < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus("writing " + path.string() + " at byte " + std::to_string(offset), errno);
    }
    p += w;
    size -= static_cast<size_t>(w);
    offset += static_cast<uint64_t>(w);
  }
  return Status::Ok();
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

Status DataSync(int fd, const std::filesystem::path& path) {
  int rc = 0;
  do {
    rc = ::fdatasync(fd);
  } while (rc != 0 && errno == EINTR);
  if (rc != 0) return ErrnoStatus("fdatasync " + path.string(), errno);
  return Status::Ok();
}

Status Truncate(int fd, uint64_t size, const std::filesystem::path& path) {
  int rc = 0;
  do {
    rc = ::ftruncate(fd, static_cast<off_t>(size));
  } while (rc != 0 && errno == EINTR);
  if (rc != 0) {
    return ErrnoStatus("truncating " + path.string() + " to " + std::to_string(size) + " bytes",
                       errno);
  }
  return Status::Ok();
}

Status SyncDirectory(const std::filesystem::path& dir) {
  SOI_ASSIGN_OR_RETURN(UniqueFd fd, Open(dir, O_RDONLY | O_DIRECTORY));
  int rc = 0;
  do {
    rc = ::fsync(fd.get());
  } while (rc != 0 && errno == EINTR);
  if (rc != 0) return ErrnoStatus("fsync of directory " + dir.string(), errno);
  return Status::Ok();
}

Result<uint64_t> FileSize(int fd, const std::filesystem::path& path) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return ErrnoStatus("fstat " + path.string(), errno);
  return static_cast<uint64_t>(st.st_size);
}

Result<std::vector<uint8_t>> ReadWholeFile(const std::filesystem::path& path) {
  SOI_ASSIGN_OR_RETURN(UniqueFd fd, Open(path, O_RDONLY));
  SOI_ASSIGN_OR_RETURN(uint64_t size, FileSize(fd.get(), path));
  std::vector<uint8_t> bytes(size);
  SOI_RETURN_IF_ERROR(PreadAll(fd.get(), bytes.data(), bytes.size(), 0, path));
  return bytes;
}

Status WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes) {
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    SOI_ASSIGN_OR_RETURN(UniqueFd fd, Open(tmp, O_WRONLY | O_CREAT | O_TRUNC));
    Status st = WriteAll(fd.get(), bytes.data(), bytes.size(), tmp);
    if (st.ok()) {
      if (::fsync(fd.get()) != 0) st = ErrnoStatus("fsync " + tmp.string(), errno);
    }
    if (!st.ok()) {
      ::unlink(tmp.c_str());
      return st;
    }
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return ErrnoStatus("renaming " + tmp.string() + " to " + path.string(), err);
  }
  return SyncDirectory(path.parent_path().empty() ? std::filesystem::path(".")
                                                  : path.parent_path());
}

}  // namespace soi::dataset::io
