// The console's WebSocket messages: one soi.v1.cart.Request per text frame in protobuf's JSON
// mapping (unknown fields refused), one soi.v1.cart.ServerMessage per frame back (lowerCamelCase
// names, enums as names, 64-bit integers as strings). Pure functions, no socket: thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "soi/v1/cart.pb.h"

namespace soi::cart::console {

// WebSocket close codes the console uses (RFC 6455 section 7.4.1).
inline constexpr std::uint16_t kCloseNormal = 1000;
inline constexpr std::uint16_t kCloseGoingAway = 1001;
inline constexpr std::uint16_t kCloseUnsupportedData = 1003;  // a binary frame
inline constexpr std::uint16_t kCloseInvalidPayload = 1007;   // not JSON of a Request
inline constexpr std::uint16_t kCloseTooBig = 1009;           // over max_message_bytes

struct DecodeResult {
  bool ok = false;
  std::uint16_t close_code = 0;  // when !ok
  std::string error;             // when !ok: names the problem (offset or field protobuf gave)
  v1::cart::Request request;     // when ok
};

// Decodes one WebSocket message. `text` is false for a binary frame.
DecodeResult DecodeRequest(std::string_view message, bool text, std::size_t max_message_bytes);
std::string EncodeServerMessage(const v1::cart::ServerMessage& message);

// A WebSocket close reason fits 123 bytes; longer text is cut at a UTF-8 boundary.
std::string CloseReason(std::string_view text);

}  // namespace soi::cart::console
