// An ApiHandler for the API servers' tests (the Unix socket's and the console's): counts what it
// is asked, answers GetStatus with a status whose time_ns counts the CurrentStatus calls, and
// says Hello as "test-cart". Thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

#include "soi/cart/api/api_handler.hpp"

namespace soi::cart::api::testing {

class RecordingHandler : public ApiHandler {
 public:
  void HandleRequest(const ClientInfo& client, const v1::cart::Request& request,
                     v1::cart::Reply* reply) override {
    ++requests;
    last_client_id = client.id;
    {
      std::lock_guard lock(mu_);
      last_client_ = client.name;
    }
    if (request.has_get_status()) *reply->mutable_status() = CurrentStatus();
  }
  v1::cart::Status CurrentStatus() override {
    v1::cart::Status s;
    s.set_time_ns(++status_calls);
    return s;
  }
  v1::cart::HelloReply Describe() override {
    v1::cart::HelloReply h;
    h.set_version(v1::cart::API_VERSION_CURRENT);
    h.set_cart_name("test-cart");
    return h;
  }
  void ClientGone(const ClientInfo&) override { ++gone; }

  std::string last_client() const {
    std::lock_guard lock(mu_);
    return last_client_;
  }
  std::atomic<int> requests{0}, status_calls{0}, gone{0};
  std::atomic<std::uint64_t> last_client_id{0};

 private:
  mutable std::mutex mu_;
  std::string last_client_;
};

}  // namespace soi::cart::api::testing
