// A sea container on a web server, read with HTTP range requests (libcurl): the prefetcher's
// reader for a walker far from the disk (vis2002's "sea of images" walked by many people at
// once, docs/serving.md).
//
// Open asks the server for the file's size, ETag and range support (HEAD) and refuses a server
// that does not serve byte ranges. Each read is a GET with `Range: bytes=A-B` and, when the
// server gave an ETag, `If-Match` with it: a sea replaced on the server mid-walk answers 412 and
// the read fails as "changed on the server" instead of mixing two containers' bytes. Handles are
// pooled (keep-alive: one connection per handle, reused), at most `max_in_flight` requests run at
// once (a caller beyond that waits), and ReadRanges merges ranges that touch or lie within
// `merge_gap_bytes` of each other into one request.
//
// Errors: 404 is kNotFound naming the URL; 412 kFailedPrecondition (the sea changed); a reply
// without 206 and the asked Content-Range, or with fewer bytes, kCorrupt naming URL and range;
// connection failures, timeouts, 408, 429 and 5xx are retried `retries` times with exponential
// backoff, then kUnavailable naming the URL, the range, the attempts and the last error.
// Thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/sea/byte_source.hpp"

namespace soi::serve {

struct HttpOptions {
  double connect_timeout_s = 3;
  // A request that moves fewer than low_speed_bytes_per_s for low_speed_s is abandoned (and
  // retried): a stalled server, not a slow one, is the failure.
  double low_speed_s = 5;
  long low_speed_bytes_per_s = 1024;
  double timeout_s = 30;                  // the whole of one request, at most
  int retries = 3;                        // after the first try
  double backoff_s = 0.05;                // before the first retry; doubled each time
  int max_in_flight = 4;                  // concurrent requests (and pooled connections)
  std::uint64_t merge_gap_bytes = 16384;  // ranges this close share one request
  std::uint64_t max_merged_bytes = 8u << 20;
  Status Validate() const;
};

// Small whole files (a published sea's manifest): GET, 200 expected, at most `max_bytes`.
Result<std::string> HttpGet(const std::string& url, const HttpOptions& options = {},
                            std::uint64_t max_bytes = 16u << 20);

class HttpSource final : public sea::ByteSource {
 public:
  static Result<std::unique_ptr<HttpSource>> Open(const std::string& url,
                                                  const HttpOptions& options = {});
  ~HttpSource() override;
  HttpSource(const HttpSource&) = delete;
  HttpSource& operator=(const HttpSource&) = delete;

  Result<std::vector<std::uint8_t>> Read(std::uint64_t offset, std::uint64_t size) override;
  Result<std::vector<std::vector<std::uint8_t>>> ReadRanges(
      std::span<const sea::ByteRange> ranges) override;
  std::uint64_t size() const override { return size_; }
  const std::string& name() const override { return url_; }
  sea::ByteSourceStats stats() const override;
  bool prefers_batches() const override { return true; }
  const std::string& etag() const { return etag_; }

 private:
  struct Pool;
  HttpSource(std::string url, HttpOptions options);
  Result<std::vector<std::uint8_t>> Fetch(std::uint64_t offset, std::uint64_t size);
  std::string url_;
  HttpOptions options_;
  std::uint64_t size_ = 0;
  std::string etag_;
  std::unique_ptr<Pool> pool_;
};

// True for http:// and https:// locations.
bool IsUrl(const std::string& location);

}  // namespace soi::serve
