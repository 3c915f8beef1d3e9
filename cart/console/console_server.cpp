#include "soi/cart/console/console_server.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cctype>
#include <chrono>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <type_traits>

#include "soi/cart/api/api_session.hpp"
#include "soi/cart/console/assets.hpp"
#include "soi/cart/console/json_codec.hpp"
#include "soi/common/core/log.hpp"

namespace soi::cart::console {

namespace pb = ::soi::v1::cart;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = net::ip::tcp;
using PlainStream = beast::tcp_stream;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;
using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

namespace {

constexpr char kCsp[] = "default-src 'self'; img-src 'self' data: blob:; connect-src 'self'";
constexpr char kBoundary[] = "soi-preview-frame";
constexpr char kCookieName[] = "soi_session";
constexpr std::size_t kMaxSessions = 1024;

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string PercentDecode(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out.push_back(' ');
    } else if (s[i] == '%' && i + 2 < s.size() &&
               std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
               std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

// The value of `key` in "a=1&key=2" (percent-decoded), or nullopt.
std::optional<std::string> FormValue(std::string_view form, std::string_view key) {
  while (!form.empty()) {
    const std::size_t amp = form.find('&');
    const std::string_view pair = form.substr(0, amp);
    const std::size_t eq = pair.find('=');
    if (PercentDecode(pair.substr(0, eq)) == key)
      return eq == std::string_view::npos ? std::string() : PercentDecode(pair.substr(eq + 1));
    if (amp == std::string_view::npos) break;
    form.remove_prefix(amp + 1);
  }
  return std::nullopt;
}

std::string CookieValue(std::string_view header, std::string_view name) {
  while (!header.empty()) {
    const std::size_t semi = header.find(';');
    std::string_view item = header.substr(0, semi);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    const std::size_t eq = item.find('=');
    if (eq != std::string_view::npos && item.substr(0, eq) == name)
      return std::string(item.substr(eq + 1));
    if (semi == std::string_view::npos) break;
    header.remove_prefix(semi + 1);
  }
  return {};
}

bool IsLoginAsset(std::string_view path) {
  return path.rfind("login", 0) == 0 || path == "style.css";
}

bool IsHtml(std::string_view content_type) {
  return content_type.rfind("text/html", 0) == 0;
}

std::string_view Sv(beast::string_view s) {
  return {s.data(), s.size()};
}

}  // namespace

class WsClientBase {
 public:
  virtual ~WsClientBase() = default;
  virtual void Deliver(const pb::ServerMessage& m,
                       const std::shared_ptr<const std::string>& json) = 0;
  virtual void CloseNow() = 0;
};

class ViewerBase {
 public:
  virtual ~ViewerBase() = default;
  virtual void Kick() = 0;
  virtual void CloseNow() = 0;
};

struct ConsoleServer::Impl {
  Impl(const ConsoleOptions& o, api::ApiHandler& h, Clock& c) : options(o), handler(h), clock(c) {
    limits.rate_limit_hz = o.rate_limit_hz;
    limits.rate_burst = o.rate_burst;
    limits.max_status_hz = o.max_status_hz;
  }

  // What a request leads to.
  struct Decision {
    enum Kind { kRespond, kWebSocket, kPreviewStream } kind = kRespond;
    Response response;
  };

  Decision Route(const Request& req, const std::string& remote);
  Response Make(const Request& req, http::status status, std::string_view type, std::string body);
  Response Unauthorized(const Request& req);
  Response LoginPage(const Request& req, http::status status);
  Response Login(const Request& req, const std::string& token, const std::string& remote);
  bool SessionValid(const Request& req);
  bool OriginAllowed(const Request& req) const;
  void Accept();
  template <class Stream>
  void StartConnection(Stream stream, std::string remote);
  void DrainOutbox();
  // Queues an event or log line for the subscribers (any thread); the oldest goes when full.
  void Publish(pb::ServerMessage m) {
    std::lock_guard lock(mutex);
    if (outbox.size() >= options.max_queued_messages) {
      outbox.pop_front();
      ++dropped;
    }
    outbox.push_back(std::move(m));
    if (!drain_posted) {
      drain_posted = true;
      net::post(ioc, [this] { DrainOutbox(); });
    }
  }
  void NotifyViewers();
  void Stop();
  std::string Url() const;

  // Fixed after Start.
  ConsoleOptions options;
  api::ApiHandler& handler;
  Clock& clock;
  api::SessionLimits limits;
  std::string token;
  bool token_created = false;
  int bound_port = 0;
  bool use_tls = false;
  std::shared_ptr<spdlog::logger> log = GetLogger("cart.console");

  std::atomic<int> ws_count{0}, viewer_count{0}, connection_count{0};
  std::atomic<std::uint64_t> dropped{0}, frames_sent{0};

  // io thread only.
  std::map<std::string, std::int64_t> sessions;  // id -> expiry (clock ns)
  std::map<std::string, std::deque<std::int64_t>> login_attempts;
  std::map<std::uint64_t, std::weak_ptr<WsClientBase>> ws_clients;
  std::map<std::uint64_t, std::weak_ptr<ViewerBase>> viewers;
  std::uint64_t next_viewer_id = 1;

  // Published from any thread, guarded by `mutex`.
  std::mutex mutex;
  std::deque<pb::ServerMessage> outbox;
  bool drain_posted = false;
  std::shared_ptr<const std::string> preview;
  std::uint64_t preview_seq = 0;
  bool preview_posted = false;

  std::optional<ssl::context> tls;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer accept_retry{ioc};
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work;
  std::thread thread;
  std::mutex stop_mutex;
};

namespace {

template <class Stream>
tcp::socket& Socket(Stream& s) {
  return beast::get_lowest_layer(s).socket();
}

template <class Stream>
constexpr bool kIsTls = std::is_same_v<Stream, TlsStream>;

// ---------------------------------------------------------------- WebSocket client

template <class Stream>
class WsClient : public WsClientBase, public std::enable_shared_from_this<WsClient<Stream>> {
 public:
  WsClient(ConsoleServer::Impl& s, Stream stream)
      : s_(s), ws_(std::move(stream)), session_(s.limits, s.handler), timer_(s.ioc) {}

  void Start(Request req) {
    req_ = std::move(req);
    beast::get_lowest_layer(ws_).expires_never();
    websocket::stream_base::timeout t{};
    t.handshake_timeout = std::chrono::seconds(10);
    t.idle_timeout = std::chrono::milliseconds(static_cast<int>(s_.options.idle_timeout_s * 1000));
    t.keep_alive_pings = true;  // ping at half the idle timeout; drop a peer that stays silent
    ws_.set_option(t);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "soi-cart-console"); }));
    // Messages up to four times the limit are read and refused with a reason; longer ones
    // make Beast itself close with 1009.
    ws_.read_message_max(std::max<std::size_t>(4 * s_.options.max_message_bytes, 65536));
    ws_.auto_fragment(false);
    ws_.async_accept(
        req_, [self = this->shared_from_this()](beast::error_code ec) { self->OnAccept(ec); });
  }

  void Deliver(const pb::ServerMessage& m,
               const std::shared_ptr<const std::string>& json) override {
    if (accepted_ && session_.Wants(m)) Enqueue(json, false);
  }

  void CloseNow() override {
    Gone();
    beast::error_code ec;
    Socket(ws_).close(ec);
  }

 private:
  void OnAccept(beast::error_code ec) {
    if (ec) {
      s_.log->debug("console: WebSocket handshake failed: {}", ec.message());
      return;
    }
    if (!s_.acceptor.is_open()) return;
    accepted_ = true;
    s_.ws_clients[session_.info().id] = this->shared_from_this();
    ++s_.ws_count;
    Read();
  }

  void Read() {
    ws_.async_read(buf_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
      self->OnRead(ec);
    });
  }

  void OnRead(beast::error_code ec) {
    if (closed_) return;
    if (ec) {
      Gone();
      return;
    }
    const auto data = buf_.cdata();
    const std::string_view message(static_cast<const char*>(data.data()), data.size());
    DecodeResult d = DecodeRequest(message, ws_.got_text(), s_.options.max_message_bytes);
    buf_.consume(buf_.size());
    if (!d.ok) {
      Fail(d.close_code, d.error);
      return;
    }
    const pb::ServerMessage reply = session_.Handle(d.request, s_.clock.NowNs());
    Enqueue(std::make_shared<const std::string>(EncodeServerMessage(reply)), false);
    ArmStatusTimer();
    Read();
  }

  // Closes with `code` and `reason`; the handler hears only ClientGone from here on.
  void Fail(std::uint16_t code, const std::string& reason) {
    s_.log->info("console: closing WebSocket of client {}: {} ({})", session_.info().id, reason,
                 code);
    Gone();
    ws_.async_close(
        websocket::close_reason(static_cast<websocket::close_code>(code), CloseReason(reason)),
        [self = this->shared_from_this()](beast::error_code) {
          beast::error_code ec;
          Socket(self->ws_).close(ec);
        });
  }

  void Gone() {
    if (closed_) return;
    closed_ = true;
    queue_.erase(queue_.begin() + (writing_ ? 1 : 0), queue_.end());
    timer_.cancel();
    session_.Close();
    if (accepted_) {
      s_.ws_clients.erase(session_.info().id);
      --s_.ws_count;
    }
  }

  void ArmStatusTimer() {
    if (closed_ || timer_armed_ || session_.status_hz() <= 0) return;
    const std::int64_t wait_ns =
        std::clamp<std::int64_t>(session_.next_status_ns() - s_.clock.NowNs(), 0, 50'000'000);
    timer_armed_ = true;
    timer_.expires_after(std::chrono::nanoseconds(wait_ns));
    timer_.async_wait([self = this->shared_from_this()](beast::error_code ec) {
      self->timer_armed_ = false;
      if (ec || self->closed_) return;
      if (self->session_.TakeStatusDue(self->s_.clock.NowNs())) {
        pb::ServerMessage m;
        *m.mutable_status() = self->s_.handler.CurrentStatus();
        self->Enqueue(std::make_shared<const std::string>(EncodeServerMessage(m)), true);
      }
      self->ArmStatusTimer();
    });
  }

  void Enqueue(std::shared_ptr<const std::string> json, bool status) {
    if (closed_) return;
    if (queue_.size() >= s_.options.max_queued_messages) {
      // The front one may be on the wire; drop the oldest status after it, else the oldest.
      const std::size_t first = writing_ ? 1 : 0;
      std::size_t victim = queue_.size();
      for (std::size_t i = first; i < queue_.size(); ++i)
        if (queue_[i].status) {
          victim = i;
          break;
        }
      if (victim == queue_.size() && first < queue_.size()) victim = first;
      ++s_.dropped;
      if (victim == queue_.size()) return;  // nothing droppable: the new one goes
      queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(victim));
    }
    queue_.push_back({std::move(json), status});
    if (!writing_) WriteNext();
  }

  void WriteNext() {
    if (queue_.empty() || closed_) {
      writing_ = false;
      return;
    }
    writing_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(*queue_.front().json),
                    [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                      self->queue_.pop_front();
                      self->writing_ = false;
                      if (ec) {
                        self->Gone();
                        return;
                      }
                      self->WriteNext();
                    });
  }

  struct Out {
    std::shared_ptr<const std::string> json;
    bool status = false;
  };
  ConsoleServer::Impl& s_;
  websocket::stream<Stream> ws_;
  api::ApiSession session_;
  net::steady_timer timer_;
  Request req_;
  beast::flat_buffer buf_;
  std::deque<Out> queue_;
  bool writing_ = false;
  bool accepted_ = false;
  bool closed_ = false;
  bool timer_armed_ = false;
};

// ---------------------------------------------------------------- MJPEG viewer

template <class Stream>
class Viewer : public ViewerBase, public std::enable_shared_from_this<Viewer<Stream>> {
 public:
  Viewer(ConsoleServer::Impl& s, Stream stream)
      : s_(s), stream_(std::move(stream)), write_timer_(s.ioc) {}

  void Start() {
    id_ = s_.next_viewer_id++;
    s_.viewers[id_] = this->shared_from_this();
    ++s_.viewer_count;
    head_ = std::string("HTTP/1.1 200 OK\r\n") +
            "Content-Type: multipart/x-mixed-replace; boundary=" + kBoundary + "\r\n" +
            "Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n" +
            "Connection: close\r\n\r\n";
    beast::get_lowest_layer(stream_).expires_never();
    // A pending read holds the viewer while no frame is due and sees the peer leave; the
    // request came without a body, so anything read is ignored.
    ReadForClose();
    writing_ = true;
    Expire();
    net::async_write(stream_, net::buffer(head_),
                     [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                       self->writing_ = false;
                       self->write_timer_.cancel();
                       if (ec) return self->CloseNow();
                       self->Kick();
                     });
  }

  void Kick() override {
    if (writing_ || closed_) return;
    std::shared_ptr<const std::string> frame;
    {
      std::lock_guard lock(s_.mutex);
      if (s_.preview_seq == sent_seq_ || !s_.preview) return;
      frame = s_.preview;
      sent_seq_ = s_.preview_seq;
    }
    frame_ = std::move(frame);
    part_ = std::string("--") + kBoundary +
            "\r\nContent-Type: image/jpeg\r\nContent-Length: " + std::to_string(frame_->size()) +
            "\r\n\r\n";
    const std::array<net::const_buffer, 3> buffers{net::buffer(part_), net::buffer(*frame_),
                                                   net::buffer(kCrLf, 2)};
    writing_ = true;
    Expire();
    net::async_write(stream_, buffers,
                     [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                       self->writing_ = false;
                       self->write_timer_.cancel();
                       if (ec) return self->CloseNow();
                       ++self->s_.frames_sent;
                       self->Kick();
                     });
  }

  void CloseNow() override {
    Gone();
    beast::error_code ec;
    Socket(stream_).close(ec);
  }

 private:
  static constexpr char kCrLf[] = "\r\n";
  void ReadForClose() {
    stream_.async_read_some(net::buffer(sink_),
                            [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                              if (ec) return self->CloseNow();
                              self->ReadForClose();
                            });
  }
  // A write that takes longer than the idle timeout drops the viewer (it stopped reading).
  void Expire() {
    write_timer_.expires_after(
        std::chrono::milliseconds(static_cast<int>(s_.options.idle_timeout_s * 1000)));
    write_timer_.async_wait([self = this->shared_from_this()](beast::error_code ec) {
      if (!ec && self->writing_) self->CloseNow();
    });
  }
  void Gone() {
    if (closed_) return;
    closed_ = true;
    write_timer_.cancel();
    s_.viewers.erase(id_);
    --s_.viewer_count;
  }

  ConsoleServer::Impl& s_;
  Stream stream_;
  std::uint64_t id_ = 0;
  std::uint64_t sent_seq_ = 0;
  std::string head_, part_;
  std::shared_ptr<const std::string> frame_;
  net::steady_timer write_timer_;
  std::array<char, 512> sink_{};
  bool writing_ = false;
  bool closed_ = false;
};

// ---------------------------------------------------------------- HTTP connection

template <class Stream>
class HttpConnection : public std::enable_shared_from_this<HttpConnection<Stream>> {
 public:
  HttpConnection(ConsoleServer::Impl& s, Stream stream, std::string remote)
      : s_(s), stream_(std::move(stream)), remote_(std::move(remote)) {
    ++s_.connection_count;
  }
  ~HttpConnection() { --s_.connection_count; }

  void Run() {
    if constexpr (kIsTls<Stream>) {
      Expire();
      stream_.async_handshake(ssl::stream_base::server,
                              [self = this->shared_from_this()](beast::error_code ec) {
                                if (!ec) self->Read();
                              });
    } else {
      Read();
    }
  }

  // Answers 503 and closes (too many connections).
  void Refuse() {
    Request req;
    req.version(11);
    Respond(s_.Make(req, http::status::service_unavailable, "text/plain; charset=utf-8",
                    "503: too many connections\n"),
            false);
  }

 private:
  void Expire() {
    beast::get_lowest_layer(stream_).expires_after(
        std::chrono::milliseconds(static_cast<int>(s_.options.idle_timeout_s * 1000)));
  }

  void Read() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(s_.options.max_header_bytes));
    parser_->body_limit(s_.options.max_body_bytes);
    Expire();
    http::async_read(
        stream_, buf_, *parser_,
        [self = this->shared_from_this()](beast::error_code ec, std::size_t) { self->OnRead(ec); });
  }

  void OnRead(beast::error_code ec) {
    if (ec == http::error::header_limit || ec == http::error::body_limit) {
      Request req;
      req.version(11);
      const bool header = ec == http::error::header_limit;
      Respond(s_.Make(req,
                      header ? http::status::request_header_fields_too_large
                             : http::status::payload_too_large,
                      "text/plain; charset=utf-8",
                      header ? "431: request header over " +
                                   std::to_string(s_.options.max_header_bytes) + " bytes\n"
                             : "413: request body over " +
                                   std::to_string(s_.options.max_body_bytes) + " bytes\n"),
              false);
      return;
    }
    if (ec) return Shutdown();
    Request req = parser_->release();
    ConsoleServer::Impl::Decision d = s_.Route(req, remote_);
    switch (d.kind) {
      case ConsoleServer::Impl::Decision::kWebSocket: {
        auto ws = std::make_shared<WsClient<Stream>>(s_, std::move(stream_));
        ws->Start(std::move(req));
        return;
      }
      case ConsoleServer::Impl::Decision::kPreviewStream: {
        auto v = std::make_shared<Viewer<Stream>>(s_, std::move(stream_));
        v->Start();
        return;
      }
      case ConsoleServer::Impl::Decision::kRespond: {
        const bool keep = d.response.keep_alive();
        Respond(std::move(d.response), keep);
        return;
      }
    }
  }

  void Respond(Response res, bool keep_alive) {
    res.keep_alive(keep_alive);
    res_ = std::move(res);
    Expire();
    http::async_write(
        stream_, res_,
        [self = this->shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
          if (ec) return;
          if (keep_alive)
            self->Read();
          else
            self->Shutdown();
        });
  }

  void Shutdown() {
    if constexpr (kIsTls<Stream>) {
      Expire();
      stream_.async_shutdown([self = this->shared_from_this()](beast::error_code) {
        beast::error_code ec;
        Socket(self->stream_).close(ec);
      });
    } else {
      beast::error_code ec;
      Socket(stream_).shutdown(tcp::socket::shutdown_send, ec);
      if (!ec) Drain();
    }
  }

  // Reads and drops what the peer still sends until it closes (or the idle timeout), so that
  // closing with unread bytes does not reset the connection under the answer just sent.
  void Drain() {
    Expire();
    stream_.async_read_some(net::buffer(drain_),
                            [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                              if (!ec) self->Drain();
                            });
  }

  ConsoleServer::Impl& s_;
  Stream stream_;
  std::string remote_;
  beast::flat_buffer buf_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Response res_;
  std::array<char, 1024> drain_{};
};

}  // namespace

// ---------------------------------------------------------------- routing

Response ConsoleServer::Impl::Make(const Request& req, http::status status, std::string_view type,
                                   std::string body) {
  Response res{status, req.version()};
  res.set(http::field::server, "soi-cart-console");
  res.set(http::field::content_type, beast::string_view(type.data(), type.size()));
  res.set("Content-Security-Policy", kCsp);
  res.set("X-Content-Type-Options", "nosniff");
  res.set("Referrer-Policy", "no-referrer");
  res.set("X-Frame-Options", "DENY");
  const bool dynamic = status != http::status::ok || IsHtml(type);
  res.set(http::field::cache_control, dynamic ? "no-store" : "no-cache");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

Response ConsoleServer::Impl::LoginPage(const Request& req, http::status status) {
  if (const EmbeddedFile* f = FindAsset("login.html"))
    return Make(req, status, f->content_type, std::string(f->bytes));
  return Make(req, status, "text/plain; charset=utf-8", "log in at /login?token=<token>\n");
}

Response ConsoleServer::Impl::Unauthorized(const Request& req) {
  const std::string_view accept = Sv(req[http::field::accept]);
  if (accept.find("text/html") != std::string_view::npos)
    return LoginPage(req, http::status::unauthorized);
  return Make(req, http::status::unauthorized, "text/plain; charset=utf-8",
              "401: log in first (GET /login?token=<token>)\n");
}

bool ConsoleServer::Impl::SessionValid(const Request& req) {
  const std::string id = CookieValue(Sv(req[http::field::cookie]), kCookieName);
  if (id.empty()) return false;
  const auto it = sessions.find(id);
  if (it == sessions.end()) return false;
  const std::int64_t now = clock.NowNs();
  if (now >= it->second) {
    sessions.erase(it);
    return false;
  }
  it->second = now + static_cast<std::int64_t>(options.session_ttl_s * 1e9);
  return true;
}

bool ConsoleServer::Impl::OriginAllowed(const Request& req) const {
  const auto it = req.find(http::field::origin);
  if (it == req.end()) return false;
  const std::string origin = Lower(Sv(it->value()));
  if (!options.allowed_origins.empty()) {
    for (const std::string& o : options.allowed_origins)
      if (Lower(o) == origin) return true;
    return false;
  }
  const std::string_view host = Sv(req[http::field::host]);
  if (host.empty()) return false;
  return origin == Lower(std::string(use_tls ? "https://" : "http://") + std::string(host));
}

Response ConsoleServer::Impl::Login(const Request& req, const std::string& given,
                                    const std::string& remote) {
  const std::int64_t now = clock.NowNs();
  std::deque<std::int64_t>& attempts = login_attempts[remote];
  while (!attempts.empty() && attempts.front() <= now - 60 * kNanosPerSecond) attempts.pop_front();
  if (static_cast<int>(attempts.size()) >= options.login_rate_per_minute) {
    log->warn("console: login attempts from {} rate limited", remote);
    return Make(req, http::status::too_many_requests, "text/plain; charset=utf-8",
                "429: more than " + std::to_string(options.login_rate_per_minute) +
                    " login attempts in a minute; wait\n");
  }
  attempts.push_back(now);
  if (!ConstantTimeEquals(given, token)) {
    log->warn("console: wrong token from {}", remote);
    return LoginPage(req, http::status::unauthorized);
  }
  Result<std::string> id = RandomHex32();
  if (!id.ok())
    return Make(req, http::status::internal_server_error, "text/plain; charset=utf-8",
                "500: " + id.status().message() + "\n");
  // Forget expired sessions; keep the table bounded.
  for (auto it = sessions.begin(); it != sessions.end();)
    it = it->second <= now ? sessions.erase(it) : std::next(it);
  while (sessions.size() >= kMaxSessions)
    sessions.erase(std::min_element(sessions.begin(), sessions.end(),
                                    [](auto& a, auto& b) { return a.second < b.second; }));
  sessions[*id] = now + static_cast<std::int64_t>(options.session_ttl_s * 1e9);
  log->info("console: login from {}", remote);
  Response res = Make(req, http::status::see_other, "text/plain; charset=utf-8", "logged in\n");
  res.set(http::field::location, "/");
  res.set(http::field::set_cookie, std::string(kCookieName) + "=" + *id +
                                       "; HttpOnly; SameSite=Strict; Path=/" +
                                       (use_tls ? "; Secure" : ""));
  return res;
}

ConsoleServer::Impl::Decision ConsoleServer::Impl::Route(const Request& req,
                                                         const std::string& remote) {
  Decision d;
  const std::string_view target = Sv(req.target());
  const std::size_t q = target.find('?');
  const std::string path = PercentDecode(target.substr(0, q));
  const std::string_view query = q == std::string_view::npos ? "" : target.substr(q + 1);
  const bool get = req.method() == http::verb::get || req.method() == http::verb::head;
  const bool post = req.method() == http::verb::post;
  auto respond = [&](Response r) {
    if (req.method() == http::verb::head) r.body().clear();
    d.response = std::move(r);
    return std::move(d);
  };
  auto not_allowed = [&] {
    return respond(Make(req, http::status::method_not_allowed, "text/plain; charset=utf-8",
                        "405: method not allowed on " + path + "\n"));
  };
  const std::string_view text = "text/plain; charset=utf-8";

  if (path == "/healthz")
    return get ? respond(Make(req, http::status::ok, text, "ok")) : not_allowed();
  if (path == "/login") {
    if (get) {
      std::optional<std::string> given = FormValue(query, "token");
      if (!given) return respond(LoginPage(req, http::status::ok));
      return respond(Login(req, *given, remote));
    }
    if (!post) return not_allowed();
    const std::string_view type = Sv(req[http::field::content_type]);
    if (type.rfind("application/x-www-form-urlencoded", 0) != 0)
      return respond(Make(req, http::status::unsupported_media_type, text,
                          "415: POST /login takes application/x-www-form-urlencoded token=...\n"));
    return respond(Login(req, FormValue(req.body(), "token").value_or(""), remote));
  }
  if (path == "/logout") {
    if (!post) return not_allowed();
    const std::string id = CookieValue(Sv(req[http::field::cookie]), kCookieName);
    if (!id.empty()) sessions.erase(id);
    Response res = Make(req, http::status::see_other, text, "logged out\n");
    res.set(http::field::location, "/login");
    res.set(http::field::set_cookie, std::string(kCookieName) +
                                         "=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0" +
                                         (use_tls ? "; Secure" : ""));
    return respond(std::move(res));
  }
  const std::string asset = path == "/" ? "index.html" : path.substr(1);
  const bool public_asset = path.size() > 1 && IsLoginAsset(asset);
  if (!public_asset && !SessionValid(req)) return respond(Unauthorized(req));
  if (path == "/ws") {
    if (!websocket::is_upgrade(req))
      return respond(
          Make(req, http::status::bad_request, text, "400: /ws takes a WebSocket upgrade\n"));
    if (!OriginAllowed(req)) {
      log->warn("console: WebSocket from {} refused: origin '{}'", remote,
                Sv(req[http::field::origin]));
      Response r = Make(req, http::status::forbidden, text, "403: origin not allowed\n");
      r.keep_alive(false);
      return respond(std::move(r));
    }
    if (static_cast<int>(ws_clients.size() + viewers.size()) >= options.max_clients) {
      Response r = Make(req, http::status::service_unavailable, text,
                        "503: " + std::to_string(options.max_clients) + " clients already\n");
      r.keep_alive(false);
      return respond(std::move(r));
    }
    d.kind = Decision::kWebSocket;
    return d;
  }
  if (!get) return not_allowed();
  if (path == "/preview.mjpeg") {
    if (static_cast<int>(ws_clients.size() + viewers.size()) >= options.max_clients) {
      Response r = Make(req, http::status::service_unavailable, text,
                        "503: " + std::to_string(options.max_clients) + " clients already\n");
      r.keep_alive(false);
      return respond(std::move(r));
    }
    d.kind = Decision::kPreviewStream;
    return d;
  }
  if (path == "/preview.jpg") {
    std::shared_ptr<const std::string> jpeg;
    {
      std::lock_guard lock(mutex);
      jpeg = preview;
    }
    if (!jpeg) return respond(Make(req, http::status::not_found, text, "404: no preview yet\n"));
    return respond(Make(req, http::status::ok, "image/jpeg", *jpeg));
  }
  if (asset.find("..") == std::string::npos)
    if (const EmbeddedFile* f = FindAsset(asset))
      return respond(Make(req, http::status::ok, f->content_type, std::string(f->bytes)));
  return respond(Make(req, http::status::not_found, text, "404: no " + path + "\n"));
}

// ---------------------------------------------------------------- accepting, publishing

template <class Stream>
void ConsoleServer::Impl::StartConnection(Stream stream, std::string remote) {
  const bool full = connection_count.load() >= options.max_connections;
  auto c = std::make_shared<HttpConnection<Stream>>(*this, std::move(stream), std::move(remote));
  if (full && !use_tls) {
    c->Refuse();
    return;
  }
  if (full) return;  // a TLS peer would need a handshake first: just close
  c->Run();
}

void ConsoleServer::Impl::Accept() {
  acceptor.async_accept(ioc, [this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
    if (ec) {
      // Out of descriptors or the like: try again shortly instead of spinning.
      log->warn("console: accept: {}", ec.message());
      accept_retry.expires_after(std::chrono::milliseconds(100));
      accept_retry.async_wait([this](beast::error_code e) {
        if (!e && acceptor.is_open()) Accept();
      });
      return;
    }
    {
      beast::error_code e2;
      const tcp::endpoint peer = socket.remote_endpoint(e2);
      std::string remote = e2 ? std::string("unknown") : peer.address().to_string();
      if (use_tls)
        StartConnection(TlsStream(std::move(socket), *tls), std::move(remote));
      else
        StartConnection(PlainStream(std::move(socket)), std::move(remote));
    }
    Accept();
  });
}

void ConsoleServer::Impl::DrainOutbox() {
  std::deque<pb::ServerMessage> published;
  {
    std::lock_guard lock(mutex);
    published.swap(outbox);
    drain_posted = false;
  }
  for (const pb::ServerMessage& m : published) {
    const auto json = std::make_shared<const std::string>(EncodeServerMessage(m));
    for (auto& [id, weak] : std::map(ws_clients))
      if (auto c = weak.lock()) c->Deliver(m, json);
  }
}

void ConsoleServer::Impl::NotifyViewers() {
  {
    std::lock_guard lock(mutex);
    preview_posted = false;
  }
  for (auto& [id, weak] : std::map(viewers))
    if (auto v = weak.lock()) v->Kick();
}

std::string ConsoleServer::Impl::Url() const {
  std::string host = options.bind;
  if (host == "0.0.0.0" || host == "::") host = "127.0.0.1";
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  return std::string(use_tls ? "https://" : "http://") + host + ":" + std::to_string(bound_port) +
         "/";
}

void ConsoleServer::Impl::Stop() {
  std::lock_guard stop_lock(stop_mutex);
  if (!thread.joinable()) return;
  net::post(ioc, [this] {
    beast::error_code ec;
    acceptor.close(ec);
    accept_retry.cancel();
    for (auto& [id, weak] : std::map(ws_clients))
      if (auto c = weak.lock()) c->CloseNow();
    for (auto& [id, weak] : std::map(viewers))
      if (auto v = weak.lock()) v->CloseNow();
    ws_clients.clear();
    viewers.clear();
    work.reset();
    ioc.stop();
  });
  thread.join();
}

// ---------------------------------------------------------------- ConsoleServer

ConsoleServer::ConsoleServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ConsoleServer::~ConsoleServer() {
  Stop();
}

Result<std::unique_ptr<ConsoleServer>> ConsoleServer::Start(const ConsoleOptions& options,
                                                            api::ApiHandler& handler,
                                                            Clock& clock) {
  SOI_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>(options, handler, clock);
  SOI_ASSIGN_OR_RETURN(ConsoleToken t, LoadOrCreateToken(options.token_file));
  impl->token = t.token;
  impl->token_created = t.created;
  if (!options.tls_cert.empty()) {
    impl->use_tls = true;
    impl->tls.emplace(ssl::context::tls_server);
    beast::error_code ec;
    impl->tls->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                               ssl::context::no_sslv3 | ssl::context::no_tlsv1 |
                               ssl::context::no_tlsv1_1,
                           ec);
    impl->tls->use_certificate_chain_file(options.tls_cert, ec);
    if (ec)
      return InvalidArgument("console.tls_cert: " + options.tls_cert + ": " + ec.message() +
                             " (expected a PEM certificate chain)");
    impl->tls->use_private_key_file(options.tls_key, ssl::context::pem, ec);
    if (ec)
      return InvalidArgument("console.tls_key: " + options.tls_key + ": " + ec.message() +
                             " (expected the PEM private key of console.tls_cert)");
  }
  beast::error_code ec;
  const net::ip::address address = net::ip::make_address(options.bind, ec);
  if (ec)
    return InvalidArgument("console.bind: '" + options.bind + "', expected an IP address (" +
                           ec.message() + ")");
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(options.port));
  Impl& s = *impl;
  s.acceptor.open(endpoint.protocol(), ec);
  if (!ec) s.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor.bind(endpoint, ec);
  if (!ec) s.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    return Unavailable("console: listening on " + options.bind + ":" +
                       std::to_string(options.port) + ": " + ec.message());
  s.bound_port = s.acceptor.local_endpoint(ec).port();
  s.work.emplace(s.ioc.get_executor());
  s.Accept();
  s.thread = std::thread([&s] {
    for (;;) {
      try {
        s.ioc.run();
        return;
      } catch (const std::exception& e) {
        s.log->error("console: io thread: {}", e.what());
      }
    }
  });
  s.log->info("console: serving {}", s.Url());
  return std::unique_ptr<ConsoleServer>(new ConsoleServer(std::move(impl)));
}

void ConsoleServer::Stop() {
  impl_->Stop();
}

void ConsoleServer::PublishEvent(const pb::Event& event) {
  pb::ServerMessage m;
  *m.mutable_event() = event;
  impl_->Publish(std::move(m));
}

void ConsoleServer::PublishLog(const pb::LogLine& line) {
  pb::ServerMessage m;
  *m.mutable_log() = line;
  impl_->Publish(std::move(m));
}

void ConsoleServer::PublishPreview(std::shared_ptr<const std::string> jpeg) {
  if (!jpeg) return;
  std::lock_guard lock(impl_->mutex);
  impl_->preview = std::move(jpeg);
  ++impl_->preview_seq;
  if (!impl_->preview_posted) {
    impl_->preview_posted = true;
    net::post(impl_->ioc, [s = impl_.get()] { s->NotifyViewers(); });
  }
}

int ConsoleServer::port() const {
  return impl_->bound_port;
}
bool ConsoleServer::tls() const {
  return impl_->use_tls;
}
std::string ConsoleServer::url() const {
  return impl_->Url();
}
std::string ConsoleServer::login_url() const {
  return impl_->Url() + "login?token=" + impl_->token;
}
bool ConsoleServer::token_created() const {
  return impl_->token_created;
}
int ConsoleServer::clients() const {
  return impl_->ws_count.load();
}
int ConsoleServer::viewers() const {
  return impl_->viewer_count.load();
}
std::uint64_t ConsoleServer::dropped_messages() const {
  return impl_->dropped.load();
}
std::uint64_t ConsoleServer::preview_frames_sent() const {
  return impl_->frames_sent.load();
}

}  // namespace soi::cart::console
