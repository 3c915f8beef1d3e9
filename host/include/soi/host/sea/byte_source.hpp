// Where a sea container's bytes come from: a local file (pread) or, through host/serve, a web
// server answering HTTP range requests. The container reader (SeaFile) and the prefetcher's
// paced reader (host/prefetch BandwidthReader) read through this interface only, so a walker
// opens a published sea the way it opens a file.
//
// Implementations are thread-safe: the prefetcher's fetch threads read at once.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::sea {

struct ByteRange {
  std::uint64_t offset = 0;
  std::uint64_t size = 0;
};

// What a source did so far (for reports: requests are what a server sees).
struct ByteSourceStats {
  std::uint64_t bytes = 0;     // bytes that came (a merged request's gaps included)
  std::uint64_t requests = 0;  // reads issued to the medium (a merged group of ranges is one)
  std::uint64_t ranges = 0;    // ranges asked for
  std::uint64_t retries = 0;   // requests repeated after a transient failure
  std::uint64_t failures = 0;  // reads that ended in an error
};

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  // Exactly `size` bytes at `offset`; fewer is kCorrupt naming the source and the byte.
  virtual Result<std::vector<std::uint8_t>> Read(std::uint64_t offset, std::uint64_t size) = 0;
  // Several ranges at once, in the order given. A source whose requests cost more than their
  // bytes (HTTP) merges ranges that touch or nearly touch into one request; the default reads
  // them one by one. Fails as a whole when any range fails.
  virtual Result<std::vector<std::vector<std::uint8_t>>> ReadRanges(
      std::span<const ByteRange> ranges);
  // Total size in bytes (a file's size; a server's Content-Length).
  virtual std::uint64_t size() const = 0;
  // The path or URL, for messages.
  virtual const std::string& name() const = 0;
  virtual ByteSourceStats stats() const = 0;
  // True when ReadRanges is cheaper than the same reads one by one (a caller may then gather).
  virtual bool prefers_batches() const { return false; }
};

// A local file, read with pread. Errors name the path (and errno's text).
Result<std::unique_ptr<ByteSource>> OpenFileSource(const std::filesystem::path& path);

}  // namespace soi::sea
