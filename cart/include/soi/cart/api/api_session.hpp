// What the control API does for one client, whatever carries its messages: the token-bucket
// rate limit (the e-stop is never limited), the Hello handshake and its version check,
// Subscribe and its status_hz check, "request without a command", dispatch to the ApiHandler,
// and the client's subscription (status period, events, logs).
//
// ApiServer (Unix SOCK_SEQPACKET, protobuf) and the console's WebSocket server (protobuf JSON)
// each keep one ApiSession per connection and call it with every decoded request.
//
// Thread-safety: an ApiSession is bound to the one thread that runs its server; it calls the
// handler on that thread. NextClientId() is thread-safe.
#pragma once

#include <cstdint>
#include <string>

#include "soi/cart/api/api_handler.hpp"
#include "soi/v1/cart.pb.h"

namespace soi::cart::api {

// Client ids come from one counter per process, so they are unique across every server in it.
std::uint64_t NextClientId();

struct SessionLimits {
  // Token bucket: sustained requests per second and burst size.
  double rate_limit_hz = 200;
  double rate_burst = 100;
  double max_status_hz = 50;
};

// Lowest status rate accepted by Subscribe (besides 0 = none): its period fits the clock.
inline constexpr double kMinStatusHz = 0.1;

class ApiSession {
 public:
  // A new client with a fresh id; the bucket starts full.
  ApiSession(const SessionLimits& limits, ApiHandler& handler);
  ~ApiSession() = default;
  ApiSession(const ApiSession&) = delete;
  ApiSession& operator=(const ApiSession&) = delete;

  const ClientInfo& info() const { return info_; }

  // Answers one decoded request at `now_ns` (the server's clock): the returned message holds
  // its Reply, with the request's id. After Close() every request is answered FAILED_PRECONDITION
  // without reaching the handler.
  v1::cart::ServerMessage Handle(const v1::cart::Request& request, std::int64_t now_ns);
  // The reply to a request that could not be decoded (MALFORMED, TOO_LARGE); id 0.
  static v1::cart::ServerMessage ErrorReply(v1::cart::ErrorCode code, const std::string& message);

  // Whether a published Event / LogLine goes to this client.
  bool Wants(const v1::cart::ServerMessage& published) const;
  bool events() const { return events_; }
  bool logs() const { return logs_; }
  double status_hz() const { return status_hz_; }
  // When the next status is due (status_hz() > 0), on the server's clock.
  std::int64_t next_status_ns() const { return next_status_ns_; }
  // True when a status is due at `now_ns`; then schedules the next one.
  bool TakeStatusDue(std::int64_t now_ns);

  // The connection is gone: tells the handler (ClientGone) once; later calls do nothing.
  void Close();
  bool closed() const { return closed_; }

 private:
  SessionLimits limits_;
  ApiHandler& handler_;
  ClientInfo info_;
  double tokens_ = 0;
  std::int64_t refilled_ns_ = 0;
  double status_hz_ = 0;
  std::int64_t next_status_ns_ = 0;
  bool events_ = false;
  bool logs_ = false;
  bool closed_ = false;
};

}  // namespace soi::cart::api
