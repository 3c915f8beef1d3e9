#include "soi/cart/console/json_codec.hpp"

#include <google/protobuf/util/json_util.h>

#include <string>

namespace soi::cart::console {

namespace pb = ::soi::v1::cart;

std::string CloseReason(std::string_view text) {
  constexpr std::size_t kMax = 123;
  if (text.size() <= kMax) return std::string(text);
  std::size_t n = kMax;
  // Back up to the first byte of a UTF-8 sequence.
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;
  return std::string(text.substr(0, n));
}

DecodeResult DecodeRequest(std::string_view message, bool text, std::size_t max_message_bytes) {
  DecodeResult r;
  if (!text) {
    r.close_code = kCloseUnsupportedData;
    r.error = "binary frame of " + std::to_string(message.size()) +
              " bytes; send one JSON soi.v1.cart.Request per text frame";
    return r;
  }
  if (message.size() > max_message_bytes) {
    r.close_code = kCloseTooBig;
    r.error = "message of " + std::to_string(message.size()) + " bytes; at most " +
              std::to_string(max_message_bytes) + " accepted";
    return r;
  }
  // The JSON parser takes objects only; a bare value or an empty frame is not a Request.
  std::size_t first = message.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos || message[first] != '{') {
    r.close_code = kCloseInvalidPayload;
    r.error = first == std::string_view::npos
                  ? std::string("empty message; expected a JSON soi.v1.cart.Request object")
                  : "byte " + std::to_string(first) + ": expected '{' of a soi.v1.cart.Request";
    return r;
  }
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const google::protobuf::util::Status s = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(message.data(), message.size()), &r.request, options);
  if (!s.ok()) {
    r.close_code = kCloseInvalidPayload;
    r.error = "not a soi.v1.cart.Request: " + std::string(s.message());
    r.request.Clear();
    return r;
  }
  r.ok = true;
  return r;
}

std::string EncodeServerMessage(const pb::ServerMessage& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = false;
  std::string out;
  const google::protobuf::util::Status s =
      google::protobuf::util::MessageToJsonString(message, &out, options);
  if (!s.ok()) return "{}";
  return out;
}

}  // namespace soi::cart::console
