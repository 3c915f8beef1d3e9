// The cart daemon's control API server (proto/soi/v1/cart.proto, docs/cart-api.md) on a Unix
// SOCK_SEQPACKET socket: one Request per packet in, one Reply per request out, and for
// subscribers the status stream, events and log lines.
//
// The server knows connections, not the cart: it decodes, enforces the packet size limit, the
// Hello handshake and a per-client command rate limit (through ApiSession, shared with the
// console), and hands every request to an ApiHandler. Authority and safety rules live in the
// handler (the daemon).
//
// Thread-safety: the server runs one thread of its own; the handler's methods are called on that
// thread only. Publish* may be called from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "soi/cart/api/api_handler.hpp"
#include "soi/cart/api/api_session.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/packet_socket.hpp"
#include "soi/common/core/status.hpp"
#include "soi/v1/cart.pb.h"

namespace soi::cart::api {

// Largest request the daemon reads; longer ones are answered ERROR_CODE_TOO_LARGE.
inline constexpr std::size_t kMaxRequestBytes = std::size_t{16} * 1024;
inline constexpr std::size_t kMaxServerMessageBytes = std::size_t{1024} * 1024;

struct ApiServerOptions {
  std::string socket_path;
  int max_clients = 16;
  // Token bucket per client: sustained requests per second and burst size. Drive commands at
  // 50 Hz plus status queries stay well inside the default.
  double rate_limit_hz = 200;
  double rate_burst = 100;
  double max_status_hz = 50;
  std::size_t max_queued_messages = 512;  // per subscriber; older ones are dropped and counted
};

class ApiServer {
 public:
  // Binds the socket (replacing a stale one) and starts the server thread.
  static Result<std::unique_ptr<ApiServer>> Start(const ApiServerOptions& options,
                                                  ApiHandler& handler, Clock& clock);
  ~ApiServer();
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  // Queued for every subscriber that asked for events (logs); sent by the server thread.
  void PublishEvent(const v1::cart::Event& event);
  void PublishLog(const v1::cart::LogLine& line);
  void Stop();

  int clients() const { return clients_.load(); }
  std::uint64_t dropped_messages() const { return dropped_.load(); }
  const std::string& path() const { return options_.socket_path; }

 private:
  ApiServer(ApiServerOptions options, ApiHandler& handler, Clock& clock)
      : options_(std::move(options)), handler_(handler), clock_(clock) {}
  void Loop();
  void Wake();

  ApiServerOptions options_;
  ApiHandler& handler_;
  Clock& clock_;
  UniqueFd listen_;
  UniqueFd wake_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<int> clients_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::mutex mutex_;  // guards outbox_
  std::deque<v1::cart::ServerMessage> outbox_;
};

}  // namespace soi::cart::api
