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

constexpr double kMinStatusHz = 0.1;

struct Connection {
  UniqueFd fd;
  ClientInfo info;
  // Token bucket (rate limit).
  double tokens = 0;
  std::int64_t refilled_ns = 0;
  // Subscription.
  double status_hz = 0;
  std::int64_t next_status_ns = 0;
  bool events = false;
  bool logs = false;
  std::deque<std::string> queued;  // serialised ServerMessages waiting for this client
};

void SetError(pb::Reply* reply, pb::ErrorCode code, const std::string& message) {
  reply->mutable_error()->set_code(code);
  reply->mutable_error()->set_message(message);
}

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
  std::uint64_t next_id = 1;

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
    pb::ServerMessage out;
    pb::Reply* reply = out.mutable_reply();
    pb::Request req;
    const std::int64_t now = clock_.NowNs();
    // Token bucket refill.
    const double dt = c.refilled_ns == 0 ? 0.0 : static_cast<double>(now - c.refilled_ns) * 1e-9;
    c.tokens = std::min(options_.rate_burst, c.tokens + dt * options_.rate_limit_hz);
    c.refilled_ns = now;
    if (p.full_size > kMaxRequestBytes) {
      SetError(reply, pb::ERROR_CODE_TOO_LARGE,
               "request of " + std::to_string(p.full_size) + " bytes; at most " +
                   std::to_string(kMaxRequestBytes) + " accepted");
    } else if (!req.ParseFromArray(p.bytes.data(), static_cast<int>(p.bytes.size()))) {
      SetError(
          reply, pb::ERROR_CODE_MALFORMED,
          "packet of " + std::to_string(p.bytes.size()) + " bytes is not a soi.v1.cart.Request");
    } else {
      reply->set_id(req.id());
      // E-stop is never rate limited: it must get through a flooding client's own burst.
      const bool estop = req.has_estop();
      if (!estop && c.tokens < 1.0) {
        SetError(reply, pb::ERROR_CODE_RATE_LIMITED,
                 "more than " + std::to_string(static_cast<int>(options_.rate_limit_hz)) +
                     " requests per second");
      } else {
        if (!estop) c.tokens -= 1.0;
        if (req.has_hello()) {
          if (req.hello().version() != pb::API_VERSION_CURRENT) {
            SetError(reply, pb::ERROR_CODE_UNSUPPORTED,
                     "API version " + std::to_string(req.hello().version()) +
                         "; this daemon speaks " + std::to_string(pb::API_VERSION_CURRENT));
          } else {
            c.info.hello_done = true;
            c.info.name = req.hello().client_name().empty() ? "client-" + std::to_string(c.info.id)
                                                            : req.hello().client_name();
            *reply->mutable_hello() = handler_.Describe();
          }
        } else if (!c.info.hello_done) {
          SetError(reply, pb::ERROR_CODE_FAILED_PRECONDITION, "send Hello first");
        } else if (req.has_subscribe()) {
          const double hz = req.subscribe().status_hz();
          // 0 (no stream) or a rate whose period fits the clock; NaN fails both tests.
          if (!(hz == 0 || (hz >= kMinStatusHz && hz <= options_.max_status_hz))) {
            SetError(reply, pb::ERROR_CODE_INVALID_ARGUMENT,
                     "subscribe.status_hz: expected 0 (none) or " + std::to_string(kMinStatusHz) +
                         ".." + std::to_string(options_.max_status_hz));
          } else {
            c.status_hz = hz;
            c.next_status_ns = now;
            c.events = req.subscribe().events();
            c.logs = req.subscribe().logs();
          }
        } else if (req.command_case() == pb::Request::COMMAND_NOT_SET) {
          SetError(reply, pb::ERROR_CODE_UNSUPPORTED, "request without a command");
        } else {
          handler_.HandleRequest(c.info, req, reply);
        }
      }
    }
    enqueue(c, Serialise(out));
  };

  for (;;) {
    if (stop_) break;
    const std::int64_t now = clock_.NowNs();
    int timeout_ms = 50;
    for (const auto& c : conns) {
      if (c->status_hz > 0) {
        const std::int64_t wait = (c->next_status_ns - now) / 1'000'000;
        timeout_ms = static_cast<int>(std::clamp<std::int64_t>(wait, 0, timeout_ms));
      }
      if (!c->queued.empty()) timeout_ms = std::min(timeout_ms, 5);
    }
    std::vector<pollfd> fds;
    fds.push_back({wake_.get(), POLLIN, 0});
    fds.push_back({listen_.get(), POLLIN, 0});
    for (const auto& c : conns) fds.push_back({c->fd.get(), POLLIN, 0});
    const int n = ::poll(fds.data(), fds.size(), timeout_ms);
    if (n < 0 && errno != EINTR) {
      log->error("cart API socket poll: {}", std::strerror(errno));
      break;
    }
    if (fds[0].revents & POLLIN) {
      std::uint64_t v;
      [[maybe_unused]] const ssize_t r = ::read(wake_.get(), &v, sizeof(v));
    }
    if (stop_) break;
    if (fds[1].revents & POLLIN) {
      UniqueFd fd(::accept4(listen_.get(), nullptr, nullptr, SOCK_CLOEXEC));
      if (fd.valid()) {
        if (static_cast<int>(conns.size()) >= options_.max_clients) {
          log->warn("cart API: refusing a connection: {} clients already", conns.size());
        } else {
          auto c = std::make_unique<Connection>();
          c->fd = std::move(fd);
          c->info.id = next_id++;
          c->tokens = options_.rate_burst;
          conns.push_back(std::move(c));
        }
      }
    }
    std::vector<bool> drop(conns.size(), false);
    for (std::size_t i = 0; i < conns.size(); ++i) {
      Connection& c = *conns[i];
      const short re = i + 2 < fds.size() ? fds[i + 2].revents : 0;
      if (re & POLLIN) {
        Result<Packet> p = ReceivePacket(c.fd.get(), kMaxRequestBytes);
        if (!p.ok() || p->closed) {
          drop[i] = true;
          continue;
        }
        handle(c, *p);
      } else if (re & (POLLHUP | POLLERR | POLLNVAL)) {
        drop[i] = true;
        continue;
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
        if ((m.has_event() && c->events) || (m.has_log() && c->logs)) enqueue(*c, bytes);
    }
    // Status stream.
    const std::int64_t t = clock_.NowNs();
    std::string status_bytes;
    for (auto& c : conns) {
      if (c->status_hz <= 0 || t < c->next_status_ns) continue;
      if (status_bytes.empty()) {
        pb::ServerMessage m;
        *m.mutable_status() = handler_.CurrentStatus();
        status_bytes = Serialise(m);
      }
      enqueue(*c, status_bytes);
      const auto period = static_cast<std::int64_t>(1e9 / c->status_hz);
      c->next_status_ns = std::max(c->next_status_ns + period, t);
    }
    for (std::size_t i = 0; i < conns.size(); ++i)
      if (!drop[i] && !flush(*conns[i])) drop[i] = true;
    for (std::size_t i = conns.size(); i-- > 0;) {
      if (!drop[i]) continue;
      handler_.ClientGone(conns[i]->info);
      conns.erase(conns.begin() + static_cast<std::ptrdiff_t>(i));
    }
    clients_ = static_cast<int>(conns.size());
  }
  for (auto& c : conns) handler_.ClientGone(c->info);
  clients_ = 0;
}

}  // namespace soi::cart::api
