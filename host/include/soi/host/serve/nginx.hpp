// Debian's nginx serving published seas: the configuration (the repo's server block,
// host/serve/nginx/soi-sea.conf, inside a generated main file), the server as a child process
// for `soi sea serve` and the load test, and its access log read back as figures.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"

namespace soi::serve {

// The repo's server block (host/serve/nginx/soi-sea.conf) as built into the program.
const std::string& NginxServerBlock();

struct NginxOptions {
  std::filesystem::path root;    // the directory with the published seas
  std::filesystem::path prefix;  // nginx's working directory: config, pid, logs, temp files
  std::string listen_address = "127.0.0.1";
  int port = 0;                 // 0: a free port on listen_address
  int workers = 1;              // worker processes (the load test's server: 2 cores, so 2)
  std::filesystem::path nginx;  // empty: `nginx` on PATH, then /usr/sbin/nginx
  Status Validate() const;
};

// The main configuration for `options` (port already chosen): the server block with its fields
// filled in, inside an http block with pid, logs and temp paths under the prefix.
std::string NginxConfig(const NginxOptions& options, int port);

// The nginx program to run: `explicit_path`, `nginx` on PATH, /usr/sbin/nginx; NotFound saying
// which package to install.
Result<std::filesystem::path> FindNginx(const std::filesystem::path& explicit_path = {});

class NginxServer {
 public:
  // Writes the configuration, starts nginx in the foreground (daemon off) and waits until it
  // accepts connections (10 s); errors quote nginx's error log.
  static Result<std::unique_ptr<NginxServer>> Start(const NginxOptions& options);
  ~NginxServer();  // Stop()
  NginxServer(const NginxServer&) = delete;
  NginxServer& operator=(const NginxServer&) = delete;

  int port() const { return port_; }
  std::string url() const;  // http://address:port
  pid_t pid() const { return pid_; }
  const std::filesystem::path& access_log() const { return access_log_; }
  const std::filesystem::path& error_log() const { return error_log_; }
  // CPU seconds (user + system) of the master and its workers so far, from /proc.
  double cpu_seconds() const;
  // Graceful stop (SIGQUIT, then SIGKILL after 5 s); returns nginx's exit status.
  int Stop();
  // Blocks until nginx exits by itself or `stop` becomes true (polled every 100 ms).
  int Wait(const volatile bool* stop);

 private:
  NginxServer() = default;
  pid_t pid_ = -1;
  int port_ = 0;
  std::string address_;
  std::filesystem::path access_log_, error_log_;
};

// The soi_sea access log summed up (the server's side of a load test).
struct AccessLogSummary {
  std::uint64_t requests = 0;
  std::uint64_t ranged = 0;      // requests with a Range header
  std::uint64_t bytes_sent = 0;  // headers included
  std::uint64_t body_bytes = 0;
  std::map<int, std::uint64_t> by_status;
  double first_s = 0, last_s = 0;  // $msec of the first and last request
  double request_time_sum_s = 0, request_time_max_s = 0;
  std::uint64_t connections = 0;  // distinct connection serials
  std::uint64_t malformed = 0;    // lines that were not in the soi_sea format
};
// Lines before `from_byte` are skipped (a log that several runs appended to).
Result<AccessLogSummary> ReadAccessLog(const std::filesystem::path& path,
                                       std::uint64_t from_byte = 0);
// The same over the log's text; a line not in the format counts as malformed, never fails.
AccessLogSummary ParseAccessLog(std::string_view text);

}  // namespace soi::serve
