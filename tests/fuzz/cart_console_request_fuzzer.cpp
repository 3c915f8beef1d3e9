// Fuzzes the console's WebSocket message decoder (JSON -> soi.v1.cart.Request) and the shared
// per-client protocol logic behind it: every input is one text frame from a client that said
// Hello. Decoding either fails with a close code and a reason or yields a Request that the
// session answers; a decoded Request must survive a JSON round trip.
#include <google/protobuf/util/json_util.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "recording_api_handler.hpp"
#include "soi/cart/api/api_session.hpp"
#include "soi/cart/console/json_codec.hpp"

namespace {

namespace pb = ::soi::v1::cart;
namespace console = ::soi::cart::console;

// Answers GetStatus and counts the rest (the API servers' unit tests use it too).
using soi::cart::api::testing::RecordingHandler;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static RecordingHandler handler;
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
  // A decoded request survives JSON round trips: after one (which may normalise, e.g. a -0.0
  // that the printer writes as -0 and the parser reads back as 0), its JSON form is a fixed
  // point. Compared as JSON, not as bytes or fields (NaN equals nothing).
  auto round_trip = [](const pb::Request& r) {
    std::string json;
    if (!google::protobuf::util::MessageToJsonString(r, &json).ok()) __builtin_trap();
    const console::DecodeResult back = console::DecodeRequest(json, true, json.size());
    if (!back.ok) __builtin_trap();
    return back.request;
  };
  const pb::Request once = round_trip(d.request);
  std::string json_once, json_twice;
  if (!google::protobuf::util::MessageToJsonString(once, &json_once).ok() ||
      !google::protobuf::util::MessageToJsonString(round_trip(once), &json_twice).ok() ||
      json_once != json_twice)
    __builtin_trap();
  return 0;
}
