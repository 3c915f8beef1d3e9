// What the control API's servers hand requests to (the daemon implements it): ApiServer on the
// Unix socket and the console's WebSocket server both call an ApiHandler, each on its own
// server thread.
#pragma once

#include <cstdint>
#include <string>

#include "soi/v1/cart.pb.h"

namespace soi::cart::api {

struct ClientInfo {
  std::uint64_t id = 0;     // unique in the process (NextClientId), across all servers
  std::string name;         // from Hello
  bool hello_done = false;  // requests before Hello are refused
};

// Called by one server thread at a time per server; a handler shared by two servers (the
// socket and the console) is called from both of their threads and must be thread-safe.
class ApiHandler {
 public:
  virtual ~ApiHandler() = default;
  // Answers one request from `client` (Hello has been handled). Sets reply->error on failure.
  virtual void HandleRequest(const ClientInfo& client, const v1::cart::Request& request,
                             v1::cart::Reply* reply) = 0;
  virtual v1::cart::Status CurrentStatus() = 0;
  virtual v1::cart::HelloReply Describe() = 0;
  // The connection closed: release what it held (control authority).
  virtual void ClientGone(const ClientInfo& client) = 0;
};

}  // namespace soi::cart::api
