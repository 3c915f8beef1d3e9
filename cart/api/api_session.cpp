#include "soi/cart/api/api_session.hpp"

#include <algorithm>
#include <atomic>

namespace soi::cart::api {

namespace pb = ::soi::v1::cart;

namespace {

void SetError(pb::Reply* reply, pb::ErrorCode code, const std::string& message) {
  reply->mutable_error()->set_code(code);
  reply->mutable_error()->set_message(message);
}

}  // namespace

std::uint64_t NextClientId() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1);
}

ApiSession::ApiSession(const SessionLimits& limits, ApiHandler& handler)
    : limits_(limits), handler_(handler) {
  info_.id = NextClientId();
  tokens_ = limits_.rate_burst;
}

pb::ServerMessage ApiSession::ErrorReply(pb::ErrorCode code, const std::string& message) {
  pb::ServerMessage out;
  SetError(out.mutable_reply(), code, message);
  return out;
}

pb::ServerMessage ApiSession::Handle(const pb::Request& req, std::int64_t now) {
  pb::ServerMessage out;
  pb::Reply* reply = out.mutable_reply();
  reply->set_id(req.id());
  if (closed_) {
    SetError(reply, pb::ERROR_CODE_FAILED_PRECONDITION, "connection closed");
    return out;
  }
  // Token bucket refill.
  const double dt = refilled_ns_ == 0 ? 0.0 : static_cast<double>(now - refilled_ns_) * 1e-9;
  tokens_ = std::min(limits_.rate_burst, tokens_ + std::max(0.0, dt) * limits_.rate_limit_hz);
  refilled_ns_ = now;
  // E-stop is never rate limited: it must get through a flooding client's own burst.
  const bool estop = req.has_estop();
  if (!estop && tokens_ < 1.0) {
    SetError(reply, pb::ERROR_CODE_RATE_LIMITED,
             "more than " + std::to_string(static_cast<int>(limits_.rate_limit_hz)) +
                 " requests per second");
    return out;
  }
  if (!estop) tokens_ -= 1.0;
  if (req.has_hello()) {
    if (req.hello().version() != pb::API_VERSION_CURRENT) {
      SetError(reply, pb::ERROR_CODE_UNSUPPORTED,
               "API version " + std::to_string(req.hello().version()) + "; this daemon speaks " +
                   std::to_string(pb::API_VERSION_CURRENT));
    } else {
      info_.hello_done = true;
      info_.name = req.hello().client_name().empty() ? "client-" + std::to_string(info_.id)
                                                     : req.hello().client_name();
      *reply->mutable_hello() = handler_.Describe();
    }
  } else if (!info_.hello_done) {
    SetError(reply, pb::ERROR_CODE_FAILED_PRECONDITION, "send Hello first");
  } else if (req.has_subscribe()) {
    const double hz = req.subscribe().status_hz();
    // 0 (no stream) or a rate whose period fits the clock; NaN fails both tests.
    if (!(hz == 0 || (hz >= kMinStatusHz && hz <= limits_.max_status_hz))) {
      SetError(reply, pb::ERROR_CODE_INVALID_ARGUMENT,
               "subscribe.status_hz: expected 0 (none) or " + std::to_string(kMinStatusHz) + ".." +
                   std::to_string(limits_.max_status_hz));
    } else {
      status_hz_ = hz;
      next_status_ns_ = now;
      events_ = req.subscribe().events();
      logs_ = req.subscribe().logs();
    }
  } else if (req.command_case() == pb::Request::COMMAND_NOT_SET) {
    SetError(reply, pb::ERROR_CODE_UNSUPPORTED, "request without a command");
  } else {
    handler_.HandleRequest(info_, req, reply);
  }
  return out;
}

bool ApiSession::Wants(const pb::ServerMessage& m) const {
  return !closed_ && ((m.has_event() && events_) || (m.has_log() && logs_));
}

bool ApiSession::TakeStatusDue(std::int64_t now) {
  if (closed_ || status_hz_ <= 0 || now < next_status_ns_) return false;
  const auto period = static_cast<std::int64_t>(1e9 / status_hz_);
  next_status_ns_ = std::max(next_status_ns_ + period, now);
  return true;
}

void ApiSession::Close() {
  if (closed_) return;
  closed_ = true;
  handler_.ClientGone(info_);
}

}  // namespace soi::cart::api
