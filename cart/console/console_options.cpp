#include "soi/cart/console/console_options.hpp"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>

namespace soi::cart::console {

using config::Node;
using config::NumberSpec;

namespace {

std::string Octal(unsigned mode) {
  char b[8];
  std::snprintf(b, sizeof(b), "%04o", mode & 07777u);
  return b;
}

bool IsHex(std::string_view s) {
  for (char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F'))) return false;
  return true;
}

}  // namespace

Status ConsoleOptions::Validate() const {
  if (bind.empty()) return InvalidArgument("console.bind: expected an IP address, got ''");
  if (port < 0 || port > 65535)
    return InvalidArgument("console.port: " + std::to_string(port) + ", expected 0..65535");
  if (token_file.empty())
    return InvalidArgument("console.token_file: expected a path (the daemon defaults it)");
  if (tls_cert.empty() != tls_key.empty())
    return InvalidArgument(
        "console.tls_cert and console.tls_key: expected both (TLS) or neither (plain HTTP)");
  for (const std::string& o : allowed_origins)
    if (o.rfind("http://", 0) != 0 && o.rfind("https://", 0) != 0)
      return InvalidArgument("console.allowed_origins: '" + o +
                             "', expected scheme://host[:port] with scheme http or https");
  if (!(rate_limit_hz > 0) || !(rate_burst >= 1))
    return InvalidArgument("console.rate_limit_hz and console.rate_burst: expected > 0 and >= 1");
  if (!(max_status_hz > 0)) return InvalidArgument("console.max_status_hz: expected > 0");
  if (login_rate_per_minute < 1)
    return InvalidArgument("console.login_rate_per_minute: expected >= 1");
  if (max_message_bytes < 64 || max_message_bytes > (16u << 20))
    return InvalidArgument("console.max_message_bytes: " + std::to_string(max_message_bytes) +
                           ", expected 64..16777216");
  if (max_clients < 1) return InvalidArgument("console.max_clients: expected >= 1");
  if (max_connections < max_clients)
    return InvalidArgument("console.max_connections: expected >= console.max_clients");
  if (!(session_ttl_s > 0)) return InvalidArgument("console.session_ttl_s: expected > 0");
  if (!(idle_timeout_s >= 1)) return InvalidArgument("console.idle_timeout_s: expected >= 1");
  if (max_queued_messages < 1) return InvalidArgument("console.max_queued_messages: expected >= 1");
  if (max_header_bytes < 1024) return InvalidArgument("console.max_header_bytes: expected >= 1024");
  if (max_body_bytes < 128) return InvalidArgument("console.max_body_bytes: expected >= 128");
  return Status::Ok();
}

ConsoleOptions ParseConsoleOptions(const Node& n) {
  ConsoleOptions o;
  n.ExpectMap({"bind", "port", "token_file", "tls_cert", "tls_key", "allowed_origins",
               "rate_limit_hz", "rate_burst", "max_status_hz", "login_rate_per_minute",
               "max_message_bytes", "max_clients", "max_connections", "session_ttl_s",
               "idle_timeout_s", "max_queued_messages", "max_header_bytes", "max_body_bytes"});
  if (!n.IsMap()) return o;
  o.bind = n.String("bind", o.bind);
  o.port = static_cast<int>(n.Integer("port", 0, 65535, o.port));
  o.token_file = n.String("token_file", o.token_file);
  o.tls_cert = n.String("tls_cert", o.tls_cert);
  o.tls_key = n.String("tls_key", o.tls_key);
  if (n.Has("tls_cert") != n.Has("tls_key"))
    n[n.Has("tls_cert") ? "tls_cert" : "tls_key"].Error(
        "tls_cert and tls_key go together: give both (TLS) or neither (plain HTTP)");
  if (const Node origins = n["allowed_origins"]; origins.defined() && !origins.IsNull()) {
    for (const Node& item : origins.Elements()) {
      std::string s = item.AsString();
      if (s.rfind("http://", 0) != 0 && s.rfind("https://", 0) != 0)
        item.ErrorExpected("an origin scheme://host[:port], e.g. 'https://cart.local:8443'");
      else
        o.allowed_origins.push_back(std::move(s));
    }
  }
  o.rate_limit_hz = n.Number("rate_limit_hz", NumberSpec::Range(1, 10000, "Hz"), o.rate_limit_hz);
  o.rate_burst = n.Number("rate_burst", NumberSpec::Range(1, 100000), o.rate_burst);
  o.max_status_hz = n.Number("max_status_hz", NumberSpec::Range(1, 1000, "Hz"), o.max_status_hz);
  o.login_rate_per_minute =
      static_cast<int>(n.Integer("login_rate_per_minute", 1, 100000, o.login_rate_per_minute));
  o.max_message_bytes = static_cast<std::size_t>(
      n.Integer("max_message_bytes", 64, 16 << 20, static_cast<std::int64_t>(o.max_message_bytes)));
  o.max_clients = static_cast<int>(n.Integer("max_clients", 1, 1024, o.max_clients));
  o.max_connections = static_cast<int>(n.Integer("max_connections", 1, 4096, o.max_connections));
  if (o.max_connections < o.max_clients)
    n["max_connections"].Error("expected at least max_clients (" + std::to_string(o.max_clients) +
                               ")");
  o.session_ttl_s =
      n.Number("session_ttl_s", NumberSpec::Range(1, 366 * 86400.0, "seconds"), o.session_ttl_s);
  o.idle_timeout_s =
      n.Number("idle_timeout_s", NumberSpec::Range(1, 3600, "seconds"), o.idle_timeout_s);
  o.max_queued_messages = static_cast<std::size_t>(n.Integer(
      "max_queued_messages", 1, 1 << 20, static_cast<std::int64_t>(o.max_queued_messages)));
  o.max_header_bytes = static_cast<std::size_t>(
      n.Integer("max_header_bytes", 1024, 1 << 20, static_cast<std::int64_t>(o.max_header_bytes)));
  o.max_body_bytes = static_cast<std::size_t>(
      n.Integer("max_body_bytes", 128, 1 << 20, static_cast<std::int64_t>(o.max_body_bytes)));
  return o;
}

Result<std::string> RandomHex32() {
  unsigned char bytes[32];
  std::size_t got = 0;
  while (got < sizeof(bytes)) {
    const ssize_t n = ::getrandom(bytes + got, sizeof(bytes) - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus("getrandom", errno);
    }
    got += static_cast<std::size_t>(n);
  }
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex;
  for (unsigned char b : bytes) {
    hex.push_back(kDigits[b >> 4]);
    hex.push_back(kDigits[b & 15]);
  }
  return hex;
}

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  if (a.size() != b.size() || a.empty()) return false;
  return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

Result<ConsoleToken> LoadOrCreateToken(const std::string& path) {
  if (path.empty()) return InvalidArgument("console.token_file: expected a path, got ''");
  ConsoleToken t;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd >= 0) {
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
      const int err = errno;
      ::close(fd);
      return ErrnoStatus("console token file " + path, err);
    }
    if (!S_ISREG(st.st_mode)) {
      ::close(fd);
      return FailedPrecondition("console token file " + path + ": not a regular file");
    }
    if ((st.st_mode & 077) != 0) {
      ::close(fd);
      return FailedPrecondition("console token file " + path + " has mode " + Octal(st.st_mode) +
                                ": group or others may read it; chmod 600 it, or delete it "
                                "to make a new token");
    }
    std::string text(256, '\0');
    const ssize_t n = ::read(fd, text.data(), text.size());
    const int err = errno;
    ::close(fd);
    if (n < 0) return ErrnoStatus("reading console token file " + path, err);
    text.resize(static_cast<std::size_t>(n));
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' '))
      text.pop_back();
    if (text.size() < 32 || text.size() > 128 || !IsHex(text))
      return Corrupt("console token file " + path +
                     ": expected one line of 32..128 hex digits; delete it to make a new token");
    t.token = std::move(text);
    return t;
  }
  if (errno != ENOENT) return ErrnoStatus("opening console token file " + path, errno);
  SOI_ASSIGN_OR_RETURN(t.token, RandomHex32());
  const int out = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (out < 0) return ErrnoStatus("creating console token file " + path, errno);
  const std::string line = t.token + "\n";
  const bool written = ::write(out, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  const int err = errno;
  const bool synced = ::fsync(out) == 0;
  ::close(out);
  if (!written || !synced) {
    ::unlink(path.c_str());
    return ErrnoStatus("writing console token file " + path, err);
  }
  t.created = true;
  return t;
}

}  // namespace soi::cart::console
