// Options of the cart console's HTTP/WebSocket server (the `console:` section of the daemon's
// config, docs/console.md) and its access token file.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/status.hpp"

namespace soi::cart::console {

struct ConsoleOptions {
  std::string bind = "127.0.0.1";
  int port = 8080;  // 0: any free port (ConsoleServer::port() tells which)
  // The access token's file; created (mode 0600) with a new token when missing. The daemon
  // passes <data_dir>/console-token when the config leaves it empty.
  std::string token_file;
  // PEM certificate chain and private key: both (TLS) or neither (plain HTTP).
  std::string tls_cert;
  std::string tls_key;
  // Origins (scheme://host[:port]) whose pages may open the WebSocket. Empty: only the server's
  // own origin, as the Host header names it.
  std::vector<std::string> allowed_origins;
  // Token bucket per WebSocket connection (commands); the e-stop is never limited.
  double rate_limit_hz = 200;
  double rate_burst = 100;
  double max_status_hz = 50;
  // Login attempts with a token, per remote address and minute (429 beyond).
  int login_rate_per_minute = 10;
  std::size_t max_message_bytes = 16384;  // one WebSocket message (close 1009 beyond)
  int max_clients = 16;                   // WebSocket connections and preview streams (503)
  int max_connections = 64;               // open TCP connections of any kind
  double session_ttl_s = 12 * 3600.0;     // a login lasts this long after its last use
  double idle_timeout_s = 30;             // HTTP keep-alive; WebSocket pings when idle
  std::size_t max_queued_messages = 256;  // per WebSocket; oldest status messages go first
  std::size_t max_header_bytes = 8192;
  std::size_t max_body_bytes = 4096;  // request bodies (POST /login)

  // Ok, or kInvalidArgument naming the field ("console.port: ...").
  Status Validate() const;
};

// Reads the `console:` map; errors are recorded in the node's Document (field and line).
ConsoleOptions ParseConsoleOptions(const config::Node& node);

struct ConsoleToken {
  std::string token;     // 64 hex digits
  bool created = false;  // the file was made now
};

// Reads the token from `path`, or makes one (32 bytes from getrandom, hex) into a new file of
// mode 0600. Refuses a file that group or others may read or write, and one that holds no token.
Result<ConsoleToken> LoadOrCreateToken(const std::string& path);
// 32 random bytes from getrandom as 64 lowercase hex digits.
Result<std::string> RandomHex32();
// Compares in time independent of where the strings differ.
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace soi::cart::console
