#include "soi/cart/api/api_server.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

#include "soi/common/core/log.hpp"

namespace soi::cart::api {

namespace pb = ::soi::v1::cart;

namespace {

struct Connection {
  Connection(UniqueFd f, const SessionLimits& limits, ApiHandler& handler)
      : fd(std::move(f)), session(limits, handler) {}
  UniqueFd fd;
  ApiSession session;
  std::deque<std::string> queued;  // serialised ServerMessages waiting for this client
};

std::string Serialise(const pb::ServerMessage& m) {
  std::string bytes;
  m.SerializeToString(&bytes);
  return bytes;
}

}  // namespace

Result<std::unique_ptr<ApiServer>> ApiServer::Start(const ApiServerOptions& options,
                                                    ApiHandler& handler, Clock& clock) {
  if (options.max_clients < 1) return InvalidArgument("api.max_clients: expected >= 1");
  if (!(options.rate_limit_hz > 0) || !(options.rate_burst >= 1))
    return InvalidArgument("api.rate_limit_hz and api.rate_burst: expected > 0 and >= 1");
  std::unique_ptr<ApiServer> s(new ApiServer(options, handler, clock));
  SOI_ASSIGN_OR_RETURN(s->listen_, ListenSeqPacket(options.socket_path, "cart API socket"));
  s->wake_.reset(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK));
  if (!s->wake_.valid()) return ErrnoStatus("eventfd", errno);
  s->thread_ = std::thread([p = s.get()] { p->Loop(); });
  return s;
}

ApiServer::~ApiServer() {
  Stop();
}

void ApiServer::Stop() {
  if (thread_.joinable()) {
    stop_ = true;
    Wake();
    thread_.join();
  }
  if (listen_.valid()) {
    listen_.reset();
    ::unlink(options_.socket_path.c_str());
  }
}

void ApiServer::Wake() {
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_.get(), &one, sizeof(one));
}

void ApiServer::PublishEvent(const pb::Event& event) {
  {
    std::lock_guard lock(mutex_);
    if (outbox_.size() >= options_.max_queued_messages) {
      outbox_.pop_front();
      ++dropped_;
    }
    *outbox_.emplace_back().mutable_event() = event;
  }
  Wake();
}

void ApiServer::PublishLog(const pb::LogLine& line) {
  {
    std::lock_guard lock(mutex_);
    if (outbox_.size() >= options_.max_queued_messages) {
      outbox_.pop_front();
      ++dropped_;
    }
    *outbox_.emplace_back().mutable_log() = line;
  }
  Wake();
}

void ApiServer::Loop() {
  auto log = GetLogger("cart.api");
  std::vector<std::unique_ptr<Connection>> conns;
  SessionLimits limits;
  limits.rate_limit_hz = options_.rate_limit_hz;
  limits.rate_burst = options_.rate_burst;
  limits.max_status_hz = options_.max_status_hz;

  auto enqueue = [&](Connection& c, std::string bytes) {
    if (c.queued.size() >= options_.max_queued_messages) {
      c.queued.pop_front();
      ++dropped_;
    }
    c.queued.push_back(std::move(bytes));
  };
  // Sends what is queued; false when the peer is gone. A full socket buffer leaves the rest
  // queued (MSG_DONTWAIT), so a slow client never stalls the others.
  auto flush = [&](Connection& c) {
    while (!c.queued.empty()) {
      const std::string& b = c.queued.front();
      const ssize_t n = ::send(c.fd.get(), b.data(), b.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK;
      c.queued.pop_front();
    }
    return true;
  };

  auto handle = [&](Connection& c, const Packet& p) {
    pb::Request req;
    pb::ServerMessage out;
    if (p.full_size > kMaxRequestBytes) {
      out =
          ApiSession::ErrorReply(pb::ERROR_CODE_TOO_LARGE,
                                 "request of " + std::to_string(p.full_size) + " bytes; at most " +
                                     std::to_string(kMaxRequestBytes) + " accepted");
    } else if (!req.ParseFromArray(p.bytes.data(), static_cast<int>(p.bytes.size()))) {
      out = ApiSession::ErrorReply(
          pb::ERROR_CODE_MALFORMED,
          "packet of " + std::to_string(p.bytes.size()) + " bytes is not a soi.v1.cart.Request");
    } else {
      out = c.session.Handle(req, clock_.NowNs());
    }
    enqueue(c, Serialise(out));
  };

  for (;;) {
    if (stop_) break;
    const std::int64_t now = clock_.NowNs();
    int timeout_ms = 50;
    for (const auto& c : conns) {
      if (c->session.status_hz() > 0) {
        const std::int64_t wait = (c->session.next_status_ns() - now) / 1'000'000;
        timeout_ms = static_cast<int>(std::clamp<std::int64_t>(wait, 0, timeout_ms));
      }
      if (!c->queued.empty()) timeout_ms = std::min(timeout_ms, 5);
    }
    std::vector<int> client_fds;
    client_fds.reserve(conns.size());
    for (const auto& c : conns) client_fds.push_back(c->fd.get());
    Result<ServerPoll> polled = PollServer(wake_.get(), listen_.get(), client_fds, timeout_ms);
    if (!polled.ok()) {
      log->error("cart API socket: {}", polled.status().ToString());
      break;
    }
    if (stop_) break;
    if (polled->accepted.valid()) {
      if (static_cast<int>(conns.size()) >= options_.max_clients) {
        log->warn("cart API: refusing a connection: {} clients already", conns.size());
      } else {
        conns.push_back(
            std::make_unique<Connection>(std::move(polled->accepted), limits, handler_));
      }
    }
    std::vector<bool> drop(conns.size(), false);
    for (std::size_t i = 0; i < client_fds.size(); ++i) {
      Connection& c = *conns[i];
      Packet p;
      switch (ReadClient(c.fd.get(), polled->client_events[i], kMaxRequestBytes, &p)) {
        case ClientReady::kPacket: handle(c, p); break;
        case ClientReady::kGone: drop[i] = true; break;
        case ClientReady::kNothing: break;
      }
    }
    // Broadcast what other threads published.
    std::deque<pb::ServerMessage> published;
    {
      std::lock_guard lock(mutex_);
      published.swap(outbox_);
    }
    for (const pb::ServerMessage& m : published) {
      const std::string bytes = Serialise(m);
      for (auto& c : conns)
        if (c->session.Wants(m)) enqueue(*c, bytes);
    }
    // Status stream.
    const std::int64_t t = clock_.NowNs();
    std::string status_bytes;
    for (auto& c : conns) {
      if (!c->session.TakeStatusDue(t)) continue;
      if (status_bytes.empty()) {
        pb::ServerMessage m;
        *m.mutable_status() = handler_.CurrentStatus();
        status_bytes = Serialise(m);
      }
      enqueue(*c, status_bytes);
    }
    for (std::size_t i = 0; i < conns.size(); ++i)
      if (!drop[i] && !flush(*conns[i])) drop[i] = true;
    for (std::size_t i = conns.size(); i-- > 0;) {
      if (!drop[i]) continue;
      conns[i]->session.Close();
      conns.erase(conns.begin() + static_cast<std::ptrdiff_t>(i));
    }
    clients_ = static_cast<int>(conns.size());
  }
  for (auto& c : conns) c->session.Close();
  clients_ = 0;
}

}  // namespace soi::cart::api
