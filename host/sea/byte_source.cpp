#include "soi/host/sea/byte_source.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>

namespace soi::sea {

Result<std::vector<std::vector<std::uint8_t>>> ByteSource::ReadRanges(
    std::span<const ByteRange> ranges) {
  std::vector<std::vector<std::uint8_t>> out;
  out.reserve(ranges.size());
  for (const ByteRange& r : ranges) {
    SOI_ASSIGN_OR_RETURN(auto bytes, Read(r.offset, r.size));
    out.push_back(std::move(bytes));
  }
  return out;
}

namespace {

class FileSource final : public ByteSource {
 public:
  FileSource(std::string name, int fd, std::uint64_t size)
      : name_(std::move(name)), fd_(fd), size_(size) {}
  ~FileSource() override { ::close(fd_); }
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;

  Result<std::vector<std::uint8_t>> Read(std::uint64_t offset, std::uint64_t size) override {
    ++requests_;
    ++ranges_;
    std::vector<std::uint8_t> bytes(size);
    std::uint64_t got = 0;
    while (got < size) {
      const ssize_t r =
          ::pread(fd_, bytes.data() + got, size - got, static_cast<off_t>(offset + got));
      if (r < 0) {
        if (errno == EINTR) continue;
        ++failures_;
        return ErrnoStatus("reading " + name_ + " at byte " + std::to_string(offset + got), errno);
      }
      if (r == 0) break;
      got += static_cast<std::uint64_t>(r);
    }
    bytes_ += got;
    if (got < size) {
      ++failures_;
      return Corrupt(name_ + ": short read at byte " + std::to_string(offset) + ": expected " +
                     std::to_string(size) + " bytes, the file gave " + std::to_string(got) +
                     " (file size " + std::to_string(size_) + ")");
    }
    return bytes;
  }
  std::uint64_t size() const override { return size_; }
  const std::string& name() const override { return name_; }
  ByteSourceStats stats() const override {
    return {bytes_.load(), requests_.load(), ranges_.load(), 0, failures_.load()};
  }

 private:
  std::string name_;
  int fd_;
  std::uint64_t size_;
  std::atomic<std::uint64_t> bytes_{0}, requests_{0}, ranges_{0}, failures_{0};
};

}  // namespace

Result<std::unique_ptr<ByteSource>> OpenFileSource(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return ErrnoStatus("opening " + path.string(), errno);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    return ErrnoStatus("stat of " + path.string(), err);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return InvalidArgument(path.string() + ": not a regular file");
  }
  return std::unique_ptr<ByteSource>(
      new FileSource(path.string(), fd, static_cast<std::uint64_t>(st.st_size)));
}

}  // namespace soi::sea
