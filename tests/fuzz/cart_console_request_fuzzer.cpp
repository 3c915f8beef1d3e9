// Fuzzes the console's WebSocket message decoder (JSON -> soi.v1.cart.Request) and the shared
// per-client protocol logic behind it: every input is one text frame from a client that said
// Hello. Decoding either fails with a close code and a reason or yields a Request that the
// session answers; a decoded Request must survive a JSON round trip.
#include <google/protobuf/util/json_util.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "soi/cart/api/api_session.hpp"
#include "soi/cart/console/json_codec.hpp"

namespace {

namespace pb = ::soi::v1::cart;
namespace console = ::soi::cart::console;

class NullHandler : public soi::cart::api::ApiHandler {
 public:
  void HandleRequest(const soi::cart::api::ClientInfo&, const pb::Request& r,
                     pb::Reply* reply) override {
    if (r.has_get_status()) *reply->mutable_status() = CurrentStatus();
  }
  pb::Status CurrentStatus() override { return {}; }
  pb::HelloReply Describe() override { return {}; }
  void ClientGone(const soi::cart::api::ClientInfo&) override {}
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static NullHandler handler;
  static soi::cart::api::ApiSession* session = [] {
    soi::cart::api::SessionLimits limits;
    limits.rate_limit_hz = 1e9;
    limits.rate_burst = 1e9;
    auto* s = new soi::cart::api::ApiSession(limits, handler);
    pb::Request hello;
    hello.mutable_hello()->set_version(pb::API_VERSION_CURRENT);
    s->Handle(hello, 1);
    return s;
  }();
  static std::int64_t now = 1;
  const std::string_view message(reinterpret_cast<const char*>(data), size);
  const console::DecodeResult d = console::DecodeRequest(message, true, 16384);
  if (!d.ok) {
    if (d.error.empty() ||
        (d.close_code != console::kCloseInvalidPayload && d.close_code != console::kCloseTooBig))
      __builtin_trap();
    if (console::CloseReason(d.error).size() > 123) __builtin_trap();
    return 0;
  }
  const pb::ServerMessage reply = session->Handle(d.request, ++now);
  if (!reply.has_reply() || reply.reply().id() != d.request.id()) __builtin_trap();
  if (console::EncodeServerMessage(reply).empty()) __builtin_trap();
  // A decoded request survives its own JSON round trip.
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(d.request, &json).ok()) __builtin_trap();
  const console::DecodeResult again = console::DecodeRequest(json, true, json.size());
  if (!again.ok || again.request.SerializeAsString() != d.request.SerializeAsString())
    __builtin_trap();
  return 0;
}
