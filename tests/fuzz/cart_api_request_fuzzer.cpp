// Fuzzes the cart API server's request decoding: every input is one packet from a client that
// has said Hello. The server must answer each (with an error or a reply) and stay up.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "recording_api_handler.hpp"
#include "soi/cart/api/api_client.hpp"
#include "soi/cart/api/api_server.hpp"

namespace {

namespace pb = ::soi::v1::cart;

// Answers GetStatus and counts the rest (the API servers' unit tests use it too).
using soi::cart::api::testing::RecordingHandler;

struct Harness {
  Harness() {
    soi::cart::api::ApiServerOptions o;
    o.socket_path =
        (std::filesystem::temp_directory_path() / ("cart-api-fuzz-" + std::to_string(getpid())))
            .string();
    o.rate_limit_hz = 1e9;
    o.rate_burst = 1e9;
    server = std::move(
        soi::cart::api::ApiServer::Start(o, handler, soi::SteadyClock::Instance()).value());
    client = std::move(soi::cart::api::ApiClient::Connect(o.socket_path, "fuzz").value());
  }
  RecordingHandler handler;
  std::unique_ptr<soi::cart::api::ApiServer> server;
  std::unique_ptr<soi::cart::api::ApiClient> client;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Harness h;
  if (size == 0) return 0;  // an empty packet reads as a closed connection
  auto reply = h.client->SendBytes(std::string(reinterpret_cast<const char*>(data), size));
  if (!reply.ok()) __builtin_trap();  // the server must answer every packet
  return 0;
}
