#include "soi/cart/api/api_client.hpp"

#include <poll.h>

#include <cerrno>

#include "soi/cart/api/api_server.hpp"

namespace soi::cart::api {

namespace pb = ::soi::v1::cart;

Status ReplyStatus(const pb::Reply& reply) {
  const std::string& m = reply.error().message();
  switch (reply.error().code()) {
    case pb::ERROR_CODE_NONE: return Status::Ok();
    case pb::ERROR_CODE_INVALID_ARGUMENT:
    case pb::ERROR_CODE_MALFORMED:
    case pb::ERROR_CODE_TOO_LARGE: return InvalidArgument(m);
    case pb::ERROR_CODE_FAILED_PRECONDITION:
    case pb::ERROR_CODE_PERMISSION_DENIED: return FailedPrecondition(m);
    case pb::ERROR_CODE_RATE_LIMITED: return Unavailable(m);
    case pb::ERROR_CODE_UNSUPPORTED: return Unsupported(m);
    default: return Internal(m);
  }
}

Result<std::unique_ptr<ApiClient>> ApiClient::Connect(const std::string& socket_path,
                                                      const std::string& client_name,
                                                      std::chrono::milliseconds reply_timeout) {
  SOI_ASSIGN_OR_RETURN(UniqueFd fd, ConnectSeqPacket(socket_path, "cart API socket"));
  std::unique_ptr<ApiClient> c(new ApiClient(std::move(fd), reply_timeout));
  pb::Request req;
  req.mutable_hello()->set_version(pb::API_VERSION_CURRENT);
  req.mutable_hello()->set_client_name(client_name);
  SOI_ASSIGN_OR_RETURN(pb::Reply reply, c->Call(std::move(req)));
  c->hello_ = reply.hello();
  return c;
}

Result<bool> ApiClient::ReadOne(int timeout_ms, pb::ServerMessage* m) {
  pollfd p{fd_.get(), POLLIN, 0};
  const int n = ::poll(&p, 1, timeout_ms);
  if (n < 0) return errno == EINTR ? Result<bool>(false) : ErrnoStatus("cart API poll", errno);
  if (n == 0) return false;
  SOI_ASSIGN_OR_RETURN(Packet pkt, ReceivePacket(fd_.get(), kMaxServerMessageBytes));
  if (pkt.closed) return Unavailable("the cart daemon closed the API connection");
  if (!m->ParseFromArray(pkt.bytes.data(), static_cast<int>(pkt.bytes.size()))) {
    return ParseError("cart API: a packet of " + std::to_string(pkt.bytes.size()) +
                      " bytes is not a soi.v1.cart.ServerMessage");
  }
  return true;
}

Result<pb::Reply> ApiClient::AwaitReply(std::optional<std::uint64_t> id) {
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      return Status(StatusCode::kTimeout, "cart API: no reply to request " +
                                              std::to_string(id.value_or(0)) + " within " +
                                              std::to_string(timeout_.count()) + " ms");
    }
    pb::ServerMessage m;
    SOI_ASSIGN_OR_RETURN(const bool got, ReadOne(static_cast<int>(left.count()), &m));
    if (!got) continue;
    // Id 0: a request the daemon could not decode (so it could not echo the id).
    if (m.has_reply() && (!id || m.reply().id() == *id || m.reply().id() == 0)) return m.reply();
    if (!m.has_reply()) queued_.push_back(std::move(m));
  }
}

Result<pb::Reply> ApiClient::CallRaw(pb::Request request) {
  const std::uint64_t id = next_id_++;
  request.set_id(id);
  std::string bytes;
  request.SerializeToString(&bytes);
  SOI_RETURN_IF_ERROR(SendPacket(fd_.get(), bytes));
  return AwaitReply(id);
}

Result<pb::Reply> ApiClient::Call(pb::Request request) {
  SOI_ASSIGN_OR_RETURN(pb::Reply reply, CallRaw(std::move(request)));
  SOI_RETURN_IF_ERROR(ReplyStatus(reply));
  return reply;
}

Result<pb::Reply> ApiClient::SendBytes(const std::string& bytes) {
  SOI_RETURN_IF_ERROR(SendPacket(fd_.get(), bytes));
  return AwaitReply(std::nullopt);
}

Result<pb::Status> ApiClient::GetStatus() {
  pb::Request req;
  req.mutable_get_status();
  SOI_ASSIGN_OR_RETURN(pb::Reply reply, Call(std::move(req)));
  return reply.status();
}

Status ApiClient::Subscribe(double status_hz, bool events, bool logs) {
  pb::Request req;
  req.mutable_subscribe()->set_status_hz(status_hz);
  req.mutable_subscribe()->set_events(events);
  req.mutable_subscribe()->set_logs(logs);
  return Call(std::move(req)).status();
}

Result<std::vector<pb::ServerMessage>> ApiClient::TakeMessages(std::chrono::milliseconds timeout) {
  if (queued_.empty()) {
    pb::ServerMessage m;
    SOI_ASSIGN_OR_RETURN(const bool got, ReadOne(static_cast<int>(timeout.count()), &m));
    if (got) queued_.push_back(std::move(m));
  }
  // Drain what is already there without waiting.
  for (;;) {
    pb::ServerMessage m;
    SOI_ASSIGN_OR_RETURN(const bool got, ReadOne(0, &m));
    if (!got) break;
    queued_.push_back(std::move(m));
  }
  std::vector<pb::ServerMessage> out(std::make_move_iterator(queued_.begin()),
                                     std::make_move_iterator(queued_.end()));
  queued_.clear();
  return out;
}

}  // namespace soi::cart::api
