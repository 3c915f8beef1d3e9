#include "soi/host/serve/http_source.hpp"

#include <curl/curl.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <numeric>
#include <thread>

namespace soi::serve {

namespace {

void GlobalInit() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

struct Reply {
  CURLcode curl = CURLE_OK;
  std::string curl_error;
  long status = 0;
  std::string body;
  bool overflow = false;                       // the body went past what was asked for
  std::map<std::string, std::string> headers;  // lower-case names
  curl_off_t content_length = -1;
};

struct Sink {
  Reply* reply;
  std::uint64_t max_bytes;
};

std::size_t OnBody(char* data, std::size_t size, std::size_t n, void* user) {
  auto* sink = static_cast<Sink*>(user);
  const std::size_t bytes = size * n;
  if (sink->reply->body.size() + bytes > sink->max_bytes) {
    sink->reply->overflow = true;
    return 0;  // stops the transfer: curl reports CURLE_WRITE_ERROR
  }
  sink->reply->body.append(data, bytes);
  return bytes;
}

std::size_t OnHeader(char* data, std::size_t size, std::size_t n, void* user) {
  auto* reply = static_cast<Reply*>(user);
  const std::string line(data, size * n);
  if (line.rfind("HTTP/", 0) == 0) reply->headers.clear();  // a new response (after a 100)
  const std::size_t colon = line.find(':');
  if (colon != std::string::npos) {
    std::string name = line.substr(0, colon);
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    std::string value = line.substr(colon + 1);
    const auto b = value.find_first_not_of(" \t");
    const auto e = value.find_last_not_of(" \t\r\n");
    reply->headers[name] = b == std::string::npos ? "" : value.substr(b, e - b + 1);
  }
  return size * n;
}

// One request on a pooled handle. `range` empty: the whole resource; `head`: HEAD.
Reply Perform(CURL* curl, const std::string& url, const HttpOptions& o, const std::string& range,
              const std::string& if_match, bool head, std::uint64_t max_bytes) {
  Reply reply;
  Sink sink{&reply, max_bytes};
  char error[CURL_ERROR_SIZE] = {0};
  curl_easy_reset(curl);  // keeps the connection cache: the next request reuses the connection
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, error);
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS,
                   static_cast<long>(std::llround(o.connect_timeout_s * 1000)));
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, static_cast<long>(std::llround(o.timeout_s * 1000)));
  curl_easy_setopt(curl, CURLOPT_LOW_SPEED_LIMIT, o.low_speed_bytes_per_s);
  curl_easy_setopt(curl, CURLOPT_LOW_SPEED_TIME,
                   std::max(1L, static_cast<long>(std::llround(o.low_speed_s))));
  curl_easy_setopt(curl, CURLOPT_TCP_KEEPALIVE, 1L);
  curl_easy_setopt(curl, CURLOPT_FOLLOWLOCATION, 0L);
  curl_easy_setopt(curl, CURLOPT_USERAGENT, "soi-sea/1");
  // The blobs are compressed already; a server that gzips them anyway is asked not to.
  curl_easy_setopt(curl, CURLOPT_ACCEPT_ENCODING, nullptr);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, OnBody);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &sink);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, OnHeader);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &reply);
  if (head) curl_easy_setopt(curl, CURLOPT_NOBODY, 1L);
  curl_slist* headers = nullptr;
  if (!range.empty()) headers = curl_slist_append(headers, ("Range: bytes=" + range).c_str());
  if (!if_match.empty()) headers = curl_slist_append(headers, ("If-Match: " + if_match).c_str());
  if (headers != nullptr) curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  reply.curl = curl_easy_perform(curl);
  if (reply.curl != CURLE_OK)
    reply.curl_error = error[0] != 0 ? error : curl_easy_strerror(reply.curl);
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &reply.status);
  curl_easy_getinfo(curl, CURLINFO_CONTENT_LENGTH_DOWNLOAD_T, &reply.content_length);
  curl_slist_free_all(headers);
  return reply;
}

// Worth another try: a busy or failing server (its error page may be cut short by the range's
// size limit), or a connection that broke without a reply that explains it.
bool Transient(const Reply& r) {
  if (r.status == 408 || r.status == 429 || (r.status >= 500 && r.status <= 599)) return true;
  return r.curl != CURLE_OK && !r.overflow && r.status != 404 && r.status != 412;
}

std::string Describe(const Reply& r) {
  if (r.curl != CURLE_OK) return r.curl_error;
  return "HTTP " + std::to_string(r.status);
}

// Waits before retry k (0-based): backoff * 2^k.
void Backoff(const HttpOptions& o, int k) {
  std::this_thread::sleep_for(std::chrono::duration<double>(o.backoff_s * std::ldexp(1.0, k)));
}

// A GET (or HEAD) of the whole resource, retried while the failure is transient; `retries`
// counts the retries when given.
Reply WholeFile(CURL* curl, const std::string& url, const HttpOptions& o, bool head,
                std::uint64_t max_bytes, std::atomic<std::uint64_t>* retries) {
  Reply r;
  for (int attempt = 0;; ++attempt) {
    r = Perform(curl, url, o, "", "", head, max_bytes);
    if (!Transient(r) || attempt >= o.retries) return r;
    if (retries != nullptr) ++*retries;
    Backoff(o, attempt);
  }
}

// A whole-resource reply's verdict: 404 is kNotFound, anything but 200 kUnavailable naming the
// URL, what came and the attempts.
Status Expect200(const Reply& r, const std::string& url, const HttpOptions& o,
                 const std::string& what) {
  if (r.curl == CURLE_OK && r.status == 404) return NotFound(url + ": not found (HTTP 404)");
  if (r.curl != CURLE_OK || r.status != 200) {
    return Unavailable(url + ": " + Describe(r) + " after " + std::to_string(o.retries + 1) +
                       " attempts; expected HTTP 200" + what);
  }
  return Status::Ok();
}

}  // namespace

Status HttpOptions::Validate() const {
  if (!(connect_timeout_s > 0) || !std::isfinite(connect_timeout_s))
    return InvalidArgument("http: connect_timeout_s must be > 0");
  if (!(timeout_s > 0) || !std::isfinite(timeout_s))
    return InvalidArgument("http: timeout_s must be > 0");
  if (!(low_speed_s > 0) || low_speed_bytes_per_s < 0)
    return InvalidArgument("http: low_speed_s must be > 0 and low_speed_bytes_per_s >= 0");
  if (retries < 0 || retries > 20) return InvalidArgument("http: retries must be in [0, 20]");
  if (!(backoff_s >= 0) || !std::isfinite(backoff_s))
    return InvalidArgument("http: backoff_s must be >= 0");
  if (max_in_flight < 1 || max_in_flight > 256)
    return InvalidArgument("http: max_in_flight must be in [1, 256]");
  if (max_merged_bytes == 0) return InvalidArgument("http: max_merged_bytes must be > 0");
  return Status::Ok();
}

bool IsUrl(const std::string& location) {
  return location.rfind("http://", 0) == 0 || location.rfind("https://", 0) == 0;
}

// Pooled easy handles: a handle keeps its connection alive between requests.
struct HttpSource::Pool {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<CURL*> free;
  int created = 0;
  int limit = 1;
  std::atomic<std::uint64_t> bytes{0}, requests{0}, ranges{0}, retries{0}, failures{0};

  ~Pool() {
    for (CURL* c : free) curl_easy_cleanup(c);
  }
  Result<CURL*> Acquire() {
    std::unique_lock lock(mutex);
    cv.wait(lock, [&] { return !free.empty() || created < limit; });
    if (!free.empty()) {
      CURL* c = free.back();
      free.pop_back();
      return c;
    }
    CURL* c = curl_easy_init();
    if (c == nullptr) return Internal("http: curl_easy_init failed");
    ++created;
    return c;
  }
  void Release(CURL* c) {
    {
      std::lock_guard lock(mutex);
      free.push_back(c);
    }
    cv.notify_one();
  }
};

Result<std::string> HttpGet(const std::string& url, const HttpOptions& options,
                            std::uint64_t max_bytes) {
  SOI_RETURN_IF_ERROR(options.Validate());
  GlobalInit();
  CURL* curl = curl_easy_init();
  if (curl == nullptr) return Internal("http: curl_easy_init failed");
  const Reply r = WholeFile(curl, url, options, false, max_bytes, nullptr);
  curl_easy_cleanup(curl);
  if (r.overflow) {
    return InvalidArgument(url + ": larger than " + std::to_string(max_bytes) +
                           " bytes; expected a small file");
  }
  SOI_RETURN_IF_ERROR(Expect200(r, url, options, ""));
  return r.body;
}

HttpSource::HttpSource(std::string url, HttpOptions options)
    : url_(std::move(url)), options_(options), pool_(std::make_unique<Pool>()) {
  pool_->limit = options_.max_in_flight;
}

HttpSource::~HttpSource() = default;

Result<std::unique_ptr<HttpSource>> HttpSource::Open(const std::string& url,
                                                     const HttpOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (!IsUrl(url)) return InvalidArgument(url + ": expected an http:// or https:// URL");
  GlobalInit();
  std::unique_ptr<HttpSource> s(new HttpSource(url, options));
  SOI_ASSIGN_OR_RETURN(CURL * curl, s->pool_->Acquire());
  const Reply r = WholeFile(curl, url, options, true, 0, &s->pool_->retries);
  s->pool_->Release(curl);
  SOI_RETURN_IF_ERROR(Expect200(r, url, options, " to HEAD"));
  if (r.content_length < 0) return Corrupt(url + ": the server sent no Content-Length");
  const auto ranges = r.headers.find("accept-ranges");
  if (ranges == r.headers.end() || ranges->second.find("bytes") == std::string::npos) {
    return FailedPrecondition(url + ": the server does not serve byte ranges (Accept-Ranges: " +
                              (ranges == r.headers.end() ? "absent" : ranges->second) +
                              "); a sea needs HTTP range requests (docs/serving.md)");
  }
  if (const auto e = r.headers.find("etag"); e != r.headers.end()) s->etag_ = e->second;
  s->size_ = static_cast<std::uint64_t>(r.content_length);
  return s;
}

Result<std::vector<std::uint8_t>> HttpSource::Fetch(std::uint64_t offset, std::uint64_t size) {
  const std::string range = std::to_string(offset) + "-" + std::to_string(offset + size - 1);
  const std::string where = url_ + " bytes " + range;
  if (offset + size > size_) {
    ++pool_->failures;
    return Corrupt(where + ": past the end of the " + std::to_string(size_) + "-byte file");
  }
  SOI_ASSIGN_OR_RETURN(CURL * curl, pool_->Acquire());
  ++pool_->requests;
  Reply r;
  std::string defect;  // why the last reply could not be taken
  int attempt = 0;
  for (;; ++attempt) {
    r = Perform(curl, url_, options_, range, etag_, false, size);
    defect.clear();
    if (r.curl == CURLE_OK && r.status == 206) {
      const auto cr = r.headers.find("content-range");
      const std::string want = "bytes " + range + "/" + std::to_string(size_);
      if (cr == r.headers.end() || cr->second != want) {
        defect = "Content-Range " +
                 (cr == r.headers.end() ? std::string("absent") : "'" + cr->second + "'") +
                 ", expected '" + want + "'";
      } else if (r.body.size() != size) {
        defect = "truncated: " + std::to_string(r.body.size()) + " of " + std::to_string(size) +
                 " bytes came";
      }
    }
    const bool transient = Transient(r) || (!defect.empty() && r.body.size() != size);
    if (!transient || attempt >= options_.retries) break;
    ++pool_->retries;
    Backoff(options_, attempt);
  }
  pool_->Release(curl);
  const std::string tries = " (" + std::to_string(attempt + 1) + " attempts)";
  Status failed;
  if (r.curl == CURLE_OK && r.status == 206 && defect.empty()) {
    pool_->bytes += size;
    return std::vector<std::uint8_t>(r.body.begin(), r.body.end());
  } else if (r.status == 404) {  // (an error page longer than the range stops early: overflow)
    failed = NotFound(where + ": not found (HTTP 404): the sea is gone from the server");
  } else if (r.status == 412) {
    failed = FailedPrecondition(where + ": the sea changed on the server (ETag is no longer " +
                                etag_ + "); open it again");
  } else if (r.status == 200) {
    failed = Corrupt(where + ": the server answered the range with the whole file (HTTP 200)");
  } else if (r.overflow) {
    failed = Corrupt(where + ": the server sent more bytes than the range holds");
  } else if (r.curl == CURLE_OK && r.status == 206) {
    failed = Corrupt(where + ": " + defect + tries);
  } else if (r.curl == CURLE_OK && !Transient(r)) {
    failed = Corrupt(where + ": HTTP " + std::to_string(r.status) + ", expected 206");
  } else {
    failed = Unavailable(where + ": " + Describe(r) + tries);
  }
  ++pool_->failures;
  return failed;
}

Result<std::vector<std::uint8_t>> HttpSource::Read(std::uint64_t offset, std::uint64_t size) {
  ++pool_->ranges;
  if (size == 0) return std::vector<std::uint8_t>();
  return Fetch(offset, size);
}

Result<std::vector<std::vector<std::uint8_t>>> HttpSource::ReadRanges(
    std::span<const sea::ByteRange> ranges) {
  pool_->ranges += ranges.size();
  std::vector<std::size_t> order(ranges.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return ranges[a].offset < ranges[b].offset; });
  std::vector<std::vector<std::uint8_t>> out(ranges.size());
  std::size_t k = 0;
  while (k < order.size()) {
    // A group: ranges in offset order while the next starts within the gap of the group's end.
    const std::uint64_t begin = ranges[order[k]].offset;
    std::uint64_t end = begin + ranges[order[k]].size;
    std::size_t j = k + 1;
    while (j < order.size()) {
      const sea::ByteRange& next = ranges[order[j]];
      const std::uint64_t next_end = std::max(end, next.offset + next.size);
      if (next.offset > end + options_.merge_gap_bytes ||
          next_end - begin > options_.max_merged_bytes)
        break;
      end = next_end;
      ++j;
    }
    if (end > begin) {
      SOI_ASSIGN_OR_RETURN(std::vector<std::uint8_t> bytes, Fetch(begin, end - begin));
      for (std::size_t m = k; m < j; ++m) {
        const sea::ByteRange& r = ranges[order[m]];
        const auto from = bytes.begin() + static_cast<std::ptrdiff_t>(r.offset - begin);
        out[order[m]].assign(from, from + static_cast<std::ptrdiff_t>(r.size));
      }
    }
    k = j;
  }
  return out;
}

sea::ByteSourceStats HttpSource::stats() const {
  return {pool_->bytes.load(), pool_->requests.load(), pool_->ranges.load(), pool_->retries.load(),
          pool_->failures.load()};
}

}  // namespace soi::serve
