// Client of the cart daemon's control API (proto/soi/v1/cart.proto): what `soi cart` and the
// hil tests link. Each Call sends one request and waits for its reply; status, event and log
// messages that arrive meanwhile are queued for TakeMessages.
//
// Not thread-safe: one thread uses a client.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/core/packet_socket.hpp"
#include "soi/common/core/status.hpp"
#include "soi/v1/cart.pb.h"

namespace soi::cart::api {

class ApiClient {
 public:
  // Connects and says Hello.
  static Result<std::unique_ptr<ApiClient>> Connect(
      const std::string& socket_path, const std::string& client_name,
      std::chrono::milliseconds reply_timeout = std::chrono::milliseconds(5000));

  const v1::cart::HelloReply& hello() const { return hello_; }

  // Sends `request` (its id is assigned here) and returns the reply; a reply carrying an error
  // becomes a Status with the daemon's message (FAILED_PRECONDITION -> kFailedPrecondition...).
  Result<v1::cart::Reply> Call(v1::cart::Request request);
  // The same, but hands back error replies as replies (for protocol tests).
  Result<v1::cart::Reply> CallRaw(v1::cart::Request request);
  // Sends raw bytes as one packet and returns the next reply, whatever its id (protocol tests).
  Result<v1::cart::Reply> SendBytes(const std::string& bytes);

  Result<v1::cart::Status> GetStatus();
  Status Subscribe(double status_hz, bool events, bool logs);
  // Messages received so far, waiting up to `timeout` for one when none is queued.
  Result<std::vector<v1::cart::ServerMessage>> TakeMessages(std::chrono::milliseconds timeout);

 private:
  ApiClient(UniqueFd fd, std::chrono::milliseconds timeout)
      : fd_(std::move(fd)), timeout_(timeout) {}
  Result<bool> ReadOne(int timeout_ms, v1::cart::ServerMessage* m);
  // The reply to `id` (any reply when nullopt).
  Result<v1::cart::Reply> AwaitReply(std::optional<std::uint64_t> id);

  UniqueFd fd_;
  std::chrono::milliseconds timeout_;
  std::uint64_t next_id_ = 1;
  v1::cart::HelloReply hello_;
  std::deque<v1::cart::ServerMessage> queued_;
};

// The Status a reply's error stands for (kOk when there is none).
Status ReplyStatus(const v1::cart::Reply& reply);

}  // namespace soi::cart::api
