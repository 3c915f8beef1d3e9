// The console server in the test process with a handler that records what reaches it, and
// Boost.Beast clients: assets, login and the session cookie, the token file, the WebSocket JSON
// API (Origin, Hello, status stream, rate limit, bad messages), the MJPEG preview, TLS, Stop.
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "recording_api_handler.hpp"
#include "soi/cart/api/api_client.hpp"
#include "soi/cart/api/api_server.hpp"
#include "soi/cart/console/assets.hpp"
#include "soi/cart/console/console_server.hpp"

namespace soi::cart::console {
namespace {

namespace pb = ::soi::v1::cart;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = net::ip::tcp;
using namespace std::chrono_literals;

using api::testing::RecordingHandler;

// Sync reads that give up instead of hanging a broken test.
void SetReceiveTimeout(tcp::socket& s, std::chrono::milliseconds t) {
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(t.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((t.count() % 1000) * 1000);
  ::setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
}

std::string ServerJson(const pb::Request& r) {
  std::string json;
  EXPECT_TRUE(google::protobuf::util::MessageToJsonString(r, &json).ok());
  return json;
}

pb::ServerMessage ParseServerMessage(const std::string& json) {
  pb::ServerMessage m;
  EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(json, &m).ok()) << json;
  return m;
}

class CartConsole : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("cart-console-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    opt_.port = 0;
    opt_.token_file = (dir_ / "console-token").string();
  }
  void TearDown() override {
    if (server_) server_->Stop();
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  void StartServer() {
    auto s = ConsoleServer::Start(opt_, handler_, SteadyClock::Instance());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(*s);
  }
  std::string Token() const {
    const std::string url = server_->login_url();
    return url.substr(url.find("token=") + 6);
  }
  std::string Host() const { return "127.0.0.1:" + std::to_string(server_->port()); }
  std::string Origin() const {
    return std::string(server_->tls() ? "https://" : "http://") + Host();
  }

  tcp::socket Connect() {
    tcp::socket s(ioc_);
    s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"),
                            static_cast<unsigned short>(server_->port())));
    SetReceiveTimeout(s, 5s);
    return s;
  }

  http::response<http::string_body> Fetch(http::verb verb, const std::string& target,
                                          const std::string& cookie = "",
                                          const std::string& body = "",
                                          const std::string& accept = "") {
    tcp::socket s = Connect();
    http::request<http::string_body> req{verb, target, 11};
    req.set(http::field::host, Host());
    if (!cookie.empty()) req.set(http::field::cookie, cookie);
    if (!accept.empty()) req.set(http::field::accept, accept);
    if (!body.empty()) {
      req.set(http::field::content_type, "application/x-www-form-urlencoded");
      req.body() = body;
    }
    req.prepare_payload();
    http::write(s, req);
    beast::flat_buffer b;
    http::response<http::string_body> res;
    http::read(s, b, res);
    return res;
  }

  // Logs in with the token; returns "soi_session=<id>".
  std::string Login() {
    auto res = Fetch(http::verb::get, "/login?token=" + Token());
    EXPECT_EQ(res.result(), http::status::see_other);
    const std::string set = std::string(res[http::field::set_cookie]);
    return set.substr(0, set.find(';'));
  }

  struct Ws {
    explicit Ws(net::io_context& ioc) : ws(ioc) {}
    websocket::stream<tcp::socket> ws;
    beast::flat_buffer buffer;
    std::string Read() {
      buffer.consume(buffer.size());
      ws.read(buffer);
      return beast::buffers_to_string(buffer.data());
    }
    pb::ServerMessage Call(const pb::Request& r) {
      ws.text(true);
      ws.write(net::buffer(ServerJson(r)));
      for (;;) {
        pb::ServerMessage m = ParseServerMessage(Read());
        if (m.has_reply()) return m;
      }
    }
  };

  // Opens /ws; `status` gets the handshake's HTTP status.
  std::unique_ptr<Ws> OpenWs(const std::string& cookie, const std::string& origin,
                             http::status* status = nullptr) {
    auto w = std::make_unique<Ws>(ioc_);
    w->ws.next_layer() = Connect();
    w->ws.set_option(websocket::stream_base::decorator([&](websocket::request_type& req) {
      if (!cookie.empty()) req.set(http::field::cookie, cookie);
      if (!origin.empty()) req.set(http::field::origin, origin);
    }));
    websocket::response_type res;
    beast::error_code ec;
    w->ws.handshake(res, Host(), "/ws", ec);
    if (status) *status = ec ? UpgradeStatus(cookie, origin) : res.result();
    if (ec) return nullptr;
    return w;
  }

  // The HTTP status a refused upgrade gets (Beast's handshake does not hand it back).
  http::status UpgradeStatus(const std::string& cookie, const std::string& origin) {
    tcp::socket s = Connect();
    http::request<http::empty_body> req{http::verb::get, "/ws", 11};
    req.set(http::field::host, Host());
    req.set(http::field::connection, "Upgrade");
    req.set(http::field::upgrade, "websocket");
    req.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
    req.set(http::field::sec_websocket_version, "13");
    if (!cookie.empty()) req.set(http::field::cookie, cookie);
    if (!origin.empty()) req.set(http::field::origin, origin);
    http::write(s, req);
    beast::flat_buffer b;
    http::response<http::string_body> res;
    http::read(s, b, res);
    return res.result();
  }

  std::unique_ptr<Ws> HelloWs(const std::string& cookie) {
    auto w = OpenWs(cookie, Origin());
    if (!w) return nullptr;
    pb::Request hello;
    hello.set_id(1);
    hello.mutable_hello()->set_version(pb::API_VERSION_CURRENT);
    hello.mutable_hello()->set_client_name("browser");
    const pb::ServerMessage m = w->Call(hello);
    EXPECT_EQ(m.reply().hello().cart_name(), "test-cart");
    return w;
  }

  net::io_context ioc_;
  std::filesystem::path dir_;
  ConsoleOptions opt_;
  RecordingHandler handler_;
  std::unique_ptr<ConsoleServer> server_;
};

TEST_F(CartConsole, HealthAndEmbeddedAssetsWithTheirTypesAndHeaders) {
  StartServer();
  auto health = Fetch(http::verb::get, "/healthz");
  EXPECT_EQ(health.result(), http::status::ok);
  EXPECT_EQ(health.body(), "ok");
  const std::string cookie = Login();
  auto index = Fetch(http::verb::get, "/", cookie);
  ASSERT_EQ(index.result(), http::status::ok);
  EXPECT_EQ(std::string(index[http::field::content_type]), "text/html; charset=utf-8");
  EXPECT_EQ(index.body(), std::string(FindAsset("index.html")->bytes));
  EXPECT_EQ(std::string(index["Content-Security-Policy"]),
            "default-src 'self'; img-src 'self' data: blob:; connect-src 'self'");
  EXPECT_EQ(std::string(index["X-Content-Type-Options"]), "nosniff");
  EXPECT_EQ(std::string(index[http::field::cache_control]), "no-store");
  for (const EmbeddedFile& f : EmbeddedAssets()) {
    auto res = Fetch(http::verb::get, "/" + std::string(f.path), cookie);
    EXPECT_EQ(res.result(), http::status::ok) << f.path;
    EXPECT_EQ(std::string(res[http::field::content_type]), f.content_type) << f.path;
    EXPECT_EQ(res.body(), std::string(f.bytes)) << f.path;
  }
  EXPECT_EQ(Fetch(http::verb::get, "/no-such.js", cookie).result(), http::status::not_found);
  EXPECT_EQ(Fetch(http::verb::get, "/../console-token", cookie).result(), http::status::not_found);
}

TEST_F(CartConsole, NoSessionGives401ButTheLoginPageIsServed) {
  StartServer();
  for (const char* path : {"/", "/index.html", "/ws", "/preview.mjpeg", "/preview.jpg"})
    EXPECT_EQ(Fetch(http::verb::get, path).result(), http::status::unauthorized) << path;
  EXPECT_EQ(Fetch(http::verb::get, "/", "soi_session=forged").result(), http::status::unauthorized);
  // A browser asking for a page gets the login page with the 401.
  auto html = Fetch(http::verb::get, "/", "", "", "text/html,*/*");
  EXPECT_EQ(html.result(), http::status::unauthorized);
  EXPECT_EQ(html.body(), std::string(FindAsset("login.html")->bytes));
  auto login = Fetch(http::verb::get, "/login");
  EXPECT_EQ(login.result(), http::status::ok);
  EXPECT_EQ(login.body(), std::string(FindAsset("login.html")->bytes));
  EXPECT_EQ(Fetch(http::verb::get, "/login.html").result(), http::status::ok);
}

TEST_F(CartConsole, LoginByGetAndPostGivesAStrictHttpOnlyCookie) {
  StartServer();
  auto get = Fetch(http::verb::get, "/login?token=" + Token());
  ASSERT_EQ(get.result(), http::status::see_other);
  EXPECT_EQ(std::string(get[http::field::location]), "/");
  const std::string set = std::string(get[http::field::set_cookie]);
  EXPECT_EQ(set.rfind("soi_session=", 0), 0u) << set;
  EXPECT_NE(set.find("; HttpOnly"), std::string::npos) << set;
  EXPECT_NE(set.find("; SameSite=Strict"), std::string::npos) << set;
  EXPECT_NE(set.find("; Path=/"), std::string::npos) << set;
  EXPECT_EQ(set.find("Secure"), std::string::npos) << set;  // plain HTTP
  const std::string cookie = set.substr(0, set.find(';'));
  EXPECT_EQ(Fetch(http::verb::get, "/", cookie).result(), http::status::ok);

  auto post = Fetch(http::verb::post, "/login", "", "token=" + Token());
  ASSERT_EQ(post.result(), http::status::see_other);
  const std::string set2 = std::string(post[http::field::set_cookie]);
  const std::string cookie2 = set2.substr(0, set2.find(';'));
  EXPECT_NE(cookie2, cookie);
  EXPECT_EQ(Fetch(http::verb::get, "/", cookie2).result(), http::status::ok);

  // Logout ends that session only.
  EXPECT_EQ(Fetch(http::verb::post, "/logout", cookie2).result(), http::status::see_other);
  EXPECT_EQ(Fetch(http::verb::get, "/", cookie2).result(), http::status::unauthorized);
  EXPECT_EQ(Fetch(http::verb::get, "/", cookie).result(), http::status::ok);
}

TEST_F(CartConsole, AWrongTokenIs401AndLoginAttemptsAreRateLimited) {
  opt_.login_rate_per_minute = 3;
  StartServer();
  std::string wrong = Token();
  wrong[0] = wrong[0] == 'a' ? 'b' : 'a';
  for (int i = 0; i < 3; ++i) {
    auto res = Fetch(http::verb::get, "/login?token=" + wrong);
    EXPECT_EQ(res.result(), http::status::unauthorized) << i;
    EXPECT_TRUE(res[http::field::set_cookie].empty());
  }
  EXPECT_EQ(Fetch(http::verb::post, "/login", "", "token=" + Token()).result(),
            http::status::too_many_requests);
  EXPECT_EQ(Fetch(http::verb::get, "/login?token=").result(), http::status::too_many_requests);
}

TEST_F(CartConsole, OversizedHeadersAndBodiesAreRefused) {
  StartServer();
  EXPECT_EQ(Fetch(http::verb::get, "/healthz", "x=" + std::string(10000, 'c')).result(),
            http::status::request_header_fields_too_large);
  EXPECT_EQ(Fetch(http::verb::post, "/login", "", "token=" + std::string(5000, 'a')).result(),
            http::status::payload_too_large);
  EXPECT_EQ(Fetch(http::verb::get, "/healthz").body(), "ok");
}

TEST_F(CartConsole, TokenFileIsCreatedPrivateAndReusedOnRestart) {
  StartServer();
  EXPECT_TRUE(server_->token_created());
  const std::string token = Token();
  EXPECT_EQ(token.size(), 64u);
  EXPECT_EQ(server_->login_url(), server_->url() + "login?token=" + token);
  EXPECT_EQ(server_->url(), "http://" + Host() + "/");
  struct stat st {};
  ASSERT_EQ(::stat(opt_.token_file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  server_->Stop();
  server_.reset();
  StartServer();
  EXPECT_FALSE(server_->token_created());
  EXPECT_EQ(Token(), token);
  server_.reset();
  ASSERT_EQ(::chmod(opt_.token_file.c_str(), 0644), 0);
  auto refused = ConsoleServer::Start(opt_, handler_, SteadyClock::Instance());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find(opt_.token_file), std::string::npos);
  EXPECT_NE(refused.status().message().find("group or others"), std::string::npos)
      << refused.status().message();
}

TEST_F(CartConsole, WebSocketNeedsASessionAndAnAllowedOrigin) {
  StartServer();
  http::status status{};
  EXPECT_EQ(OpenWs("", Origin(), &status), nullptr);
  EXPECT_EQ(status, http::status::unauthorized);
  const std::string cookie = Login();
  EXPECT_EQ(OpenWs(cookie, "", &status), nullptr);
  EXPECT_EQ(status, http::status::forbidden);
  EXPECT_EQ(OpenWs(cookie, "http://evil.example", &status), nullptr);
  EXPECT_EQ(status, http::status::forbidden);
  EXPECT_EQ(OpenWs(cookie, "https://" + Host(), &status), nullptr);  // wrong scheme
  EXPECT_EQ(status, http::status::forbidden);
  EXPECT_NE(OpenWs(cookie, Origin(), &status), nullptr);
  EXPECT_EQ(status, http::status::switching_protocols);
}

TEST_F(CartConsole, ListedOriginsReplaceTheDefault) {
  opt_.allowed_origins = {"https://cart.example"};
  StartServer();
  const std::string cookie = Login();
  http::status status{};
  EXPECT_EQ(OpenWs(cookie, Origin(), &status), nullptr);
  EXPECT_EQ(status, http::status::forbidden);
  EXPECT_NE(OpenWs(cookie, "https://cart.example", &status), nullptr);
}

TEST_F(CartConsole, HelloAndGetStatusInJson) {
  StartServer();
  auto w = OpenWs(Login(), Origin());
  ASSERT_NE(w, nullptr);
  // Before Hello: refused, the handler never sees it.
  pb::Request early;
  early.set_id(9);
  early.mutable_get_status();
  const pb::ServerMessage refused = w->Call(early);
  EXPECT_EQ(refused.reply().id(), 9u);
  EXPECT_EQ(refused.reply().error().code(), pb::ERROR_CODE_FAILED_PRECONDITION);
  EXPECT_EQ(handler_.requests.load(), 0);
  // The raw JSON of a Hello as a page would write it.
  w->ws.text(true);
  w->ws.write(net::buffer(
      std::string(R"({"id":"1","hello":{"version":"API_VERSION_CURRENT","clientName":"page"}})")));
  const std::string hello_json = w->Read();
  EXPECT_NE(hello_json.find(R"("cartName":"test-cart")"), std::string::npos) << hello_json;
  EXPECT_NE(hello_json.find(R"("id":"1")"), std::string::npos) << hello_json;
  pb::Request get;
  get.set_id(2);
  get.mutable_get_status();
  const pb::ServerMessage m = w->Call(get);
  EXPECT_EQ(m.reply().id(), 2u);
  EXPECT_EQ(m.reply().error().code(), pb::ERROR_CODE_NONE);
  EXPECT_GT(m.reply().status().time_ns(), 0);
  EXPECT_EQ(handler_.requests.load(), 1);
  EXPECT_EQ(server_->clients(), 1);
}

TEST_F(CartConsole, ClientIdsAreUniqueAcrossTheSocketAndTheConsole) {
  StartServer();
  api::ApiServerOptions ao;
  ao.socket_path = (dir_ / "api.sock").string();
  auto api_server = api::ApiServer::Start(ao, handler_, SteadyClock::Instance());
  ASSERT_TRUE(api_server.ok()) << api_server.status().ToString();
  auto native = api::ApiClient::Connect(ao.socket_path, "native");
  ASSERT_TRUE(native.ok()) << native.status().ToString();
  ASSERT_TRUE((*native)->GetStatus().ok());
  const std::uint64_t native_id = handler_.last_client_id.load();
  auto w = HelloWs(Login());
  ASSERT_NE(w, nullptr);
  pb::Request get;
  get.set_id(2);
  get.mutable_get_status();
  ASSERT_EQ(w->Call(get).reply().error().code(), pb::ERROR_CODE_NONE);
  EXPECT_NE(handler_.last_client_id.load(), native_id);
  native->reset();
  (*api_server)->Stop();
}

TEST_F(CartConsole, StatusStreamAtTheAskedRateAndPublishedEvents) {
  StartServer();
  auto w = HelloWs(Login());
  ASSERT_NE(w, nullptr);
  pb::Request sub;
  sub.set_id(2);
  sub.mutable_subscribe()->set_status_hz(20);
  sub.mutable_subscribe()->set_events(true);
  ASSERT_EQ(w->Call(sub).reply().error().code(), pb::ERROR_CODE_NONE);
  pb::Event e;
  e.set_what("test-event");
  server_->PublishEvent(e);
  pb::LogLine l;
  l.set_text("not subscribed");
  server_->PublishLog(l);
  int statuses = 0, events = 0, logs = 0;
  SetReceiveTimeout(w->ws.next_layer(), 100ms);
  const auto end = std::chrono::steady_clock::now() + 600ms;
  while (std::chrono::steady_clock::now() < end) {
    beast::error_code ec;
    w->buffer.consume(w->buffer.size());
    w->ws.read(w->buffer, ec);
    if (ec) continue;
    const pb::ServerMessage m = ParseServerMessage(beast::buffers_to_string(w->buffer.data()));
    statuses += m.has_status();
    events += m.has_event() && m.event().what() == "test-event";
    logs += m.has_log();
  }
  EXPECT_GE(statuses, 5);
  EXPECT_LE(statuses, 20);
  EXPECT_EQ(events, 1);
  EXPECT_EQ(logs, 0);
}

TEST_F(CartConsole, AbsurdStatusRatesAreRefused) {
  StartServer();
  auto w = HelloWs(Login());
  ASSERT_NE(w, nullptr);
  w->ws.text(true);
  w->ws.write(net::buffer(std::string(R"({"id":"3","subscribe":{"statusHz":1e9}})")));
  const pb::ServerMessage m = ParseServerMessage(w->Read());
  EXPECT_EQ(m.reply().error().code(), pb::ERROR_CODE_INVALID_ARGUMENT);
  EXPECT_NE(m.reply().error().message().find("status_hz"), std::string::npos);
}

TEST_F(CartConsole, AnEstopWhileRateLimitedStillPasses) {
  opt_.rate_limit_hz = 10;
  opt_.rate_burst = 5;
  StartServer();
  auto w = HelloWs(Login());  // Hello takes one token
  ASSERT_NE(w, nullptr);
  int limited = 0;
  for (int i = 0; i < 20; ++i) {
    pb::Request r;
    r.set_id(10 + i);
    r.mutable_get_status();
    limited += w->Call(r).reply().error().code() == pb::ERROR_CODE_RATE_LIMITED;
  }
  EXPECT_GE(limited, 10);
  const int before = handler_.requests.load();
  pb::Request e;
  e.set_id(99);
  e.mutable_estop()->set_reason("console");
  const pb::ServerMessage m = w->Call(e);
  EXPECT_EQ(m.reply().id(), 99u);
  EXPECT_EQ(m.reply().error().code(), pb::ERROR_CODE_NONE);
  EXPECT_EQ(handler_.requests.load(), before + 1);
}

TEST_F(CartConsole, BadMessagesCloseOnlyTheirConnection) {
  opt_.max_message_bytes = 1024;
  StartServer();
  const std::string cookie = Login();
  auto good = HelloWs(cookie);
  ASSERT_NE(good, nullptr);
  struct Case {
    std::string payload;
    bool binary;
    std::uint16_t code;
    std::string reason_has;
  };
  const std::vector<Case> cases = {
      {R"({"id":"1","getStatus":)", false, 1007, "Request"},
      {R"({"id":"1","teleport":{}})", false, 1007, "teleport"},
      {"[1,2]", false, 1007, "byte 0"},
      {R"({"id":"1","getStatus":{}})", true, 1003, "binary"},
      {"{" + std::string(2000, ' ') + "}", false, 1009, "2002 bytes"},
  };
  for (const Case& c : cases) {
    auto bad = HelloWs(cookie);
    ASSERT_NE(bad, nullptr);
    const int requests = handler_.requests.load();
    const int gone = handler_.gone.load();
    bad->ws.binary(c.binary);
    bad->ws.write(net::buffer(c.payload));
    beast::error_code ec;
    bad->buffer.consume(bad->buffer.size());
    bad->ws.read(bad->buffer, ec);
    EXPECT_EQ(ec, websocket::error::closed) << c.payload.substr(0, 40) << ": " << ec.message();
    EXPECT_EQ(bad->ws.reason().code, c.code) << c.payload.substr(0, 40);
    EXPECT_NE(std::string(bad->ws.reason().reason.c_str()).find(c.reason_has), std::string::npos)
        << bad->ws.reason().reason.c_str();
    EXPECT_EQ(handler_.requests.load(), requests);
    for (int i = 0; i < 100 && handler_.gone.load() == gone; ++i) std::this_thread::sleep_for(5ms);
    EXPECT_EQ(handler_.gone.load(), gone + 1);
    // The other connection carries on.
    pb::Request get;
    get.set_id(5);
    get.mutable_get_status();
    EXPECT_EQ(good->Call(get).reply().error().code(), pb::ERROR_CODE_NONE);
    EXPECT_EQ(handler_.requests.load(), requests + 1);
  }
}

TEST_F(CartConsole, ASlowConsumerLosesOldMessagesNotTheConnection) {
  opt_.max_queued_messages = 8;
  StartServer();
  auto w = HelloWs(Login());
  ASSERT_NE(w, nullptr);
  const int small = 4096;
  ::setsockopt(w->ws.next_layer().native_handle(), SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  pb::Request sub;
  sub.set_id(2);
  sub.mutable_subscribe()->set_events(true);
  ASSERT_EQ(w->Call(sub).reply().error().code(), pb::ERROR_CODE_NONE);
  // Far more than the socket buffers hold, while the client reads nothing.
  for (int i = 0; i < 2000; ++i) {
    pb::Event e;
    e.set_sequence(static_cast<std::uint64_t>(i));
    e.set_detail(std::string(8192, 'd'));
    server_->PublishEvent(e);
  }
  pb::Event last;
  last.set_what("last");
  server_->PublishEvent(last);
  for (int i = 0; i < 200 && server_->dropped_messages() == 0; ++i)
    std::this_thread::sleep_for(10ms);
  EXPECT_GT(server_->dropped_messages(), 0u);
  // The connection lives, and the newest event arrives.
  bool got_last = false;
  for (int i = 0; i < 2100 && !got_last; ++i)
    got_last = ParseServerMessage(w->Read()).event().what() == "last";
  EXPECT_TRUE(got_last);
}

TEST_F(CartConsole, ASilentPeerIsDropped) {
  opt_.idle_timeout_s = 1;
  StartServer();
  auto w = HelloWs(Login());
  ASSERT_NE(w, nullptr);
  // This client neither reads nor answers the server's pings.
  for (int i = 0; i < 400 && handler_.gone.load() == 0; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(handler_.gone.load(), 1);
  EXPECT_EQ(server_->clients(), 0);
}

TEST_F(CartConsole, ClientsBeyondTheLimitGet503) {
  opt_.max_clients = 1;
  StartServer();
  const std::string cookie = Login();
  auto first = OpenWs(cookie, Origin());
  ASSERT_NE(first, nullptr);
  for (int i = 0; i < 100 && server_->clients() < 1; ++i) std::this_thread::sleep_for(5ms);
  http::status status{};
  EXPECT_EQ(OpenWs(cookie, Origin(), &status), nullptr);
  EXPECT_EQ(status, http::status::service_unavailable);
}

// Reads one MJPEG part from `s` (after the response head); returns its body.
class MjpegReader {
 public:
  explicit MjpegReader(tcp::socket s) : s_(std::move(s)) {}
  std::string Head() { return Until("\r\n\r\n"); }
  std::string Part() {
    const std::string head = Until("\r\n\r\n");
    EXPECT_NE(head.find("Content-Type: image/jpeg"), std::string::npos) << head;
    const std::size_t at = head.find("Content-Length: ");
    if (at == std::string::npos) return {};
    const std::size_t n = std::stoul(head.substr(at + 16));
    Fill(n + 2);
    std::string body = data_.substr(0, n);
    data_.erase(0, n + 2);
    return body;
  }
  tcp::socket& socket() { return s_; }

 private:
  void Fill(std::size_t n) {
    char buf[65536];
    while (data_.size() < n) {
      const std::size_t got = s_.read_some(net::buffer(buf));
      data_.append(buf, got);
    }
  }
  std::string Until(const std::string& marker) {
    char buf[4096];
    std::size_t at = 0;
    while ((at = data_.find(marker)) == std::string::npos) {
      const std::size_t got = s_.read_some(net::buffer(buf));
      data_.append(buf, got);
    }
    std::string head = data_.substr(0, at + marker.size());
    data_.erase(0, at + marker.size());
    return head;
  }
  tcp::socket s_;
  std::string data_;
};

MjpegReader OpenPreview(tcp::socket s, const std::string& host, const std::string& cookie) {
  const std::string req =
      "GET /preview.mjpeg HTTP/1.1\r\nHost: " + host + "\r\nCookie: " + cookie + "\r\n\r\n";
  net::write(s, net::buffer(req));
  return MjpegReader(std::move(s));
}

TEST_F(CartConsole, PreviewDeliversTheNewestJpegToTwoViewers) {
  StartServer();
  const std::string cookie = Login();
  EXPECT_EQ(Fetch(http::verb::get, "/preview.jpg", cookie).result(), http::status::not_found);
  MjpegReader a = OpenPreview(Connect(), Host(), cookie);
  MjpegReader b = OpenPreview(Connect(), Host(), cookie);
  const std::string head = a.Head();
  EXPECT_NE(head.find("200 OK"), std::string::npos) << head;
  EXPECT_NE(head.find("multipart/x-mixed-replace; boundary="), std::string::npos) << head;
  b.Head();
  for (int i = 0; i < 100 && server_->viewers() < 2; ++i) std::this_thread::sleep_for(5ms);
  ASSERT_EQ(server_->viewers(), 2);
  server_->PublishPreview(std::make_shared<const std::string>("\xff\xd8 frame-1 \xff\xd9"));
  EXPECT_EQ(a.Part(), "\xff\xd8 frame-1 \xff\xd9");
  EXPECT_EQ(b.Part(), "\xff\xd8 frame-1 \xff\xd9");
  // A burst: each viewer ends on the newest frame, skipping some on the way.
  for (int i = 2; i <= 30; ++i)
    server_->PublishPreview(std::make_shared<const std::string>("frame-" + std::to_string(i)));
  for (MjpegReader* r : {&a, &b}) {
    std::string last;
    int parts = 0;
    while (last != "frame-30" && parts < 40) {
      last = r->Part();
      ++parts;
    }
    EXPECT_EQ(last, "frame-30");
  }
  auto single = Fetch(http::verb::get, "/preview.jpg", cookie);
  EXPECT_EQ(single.result(), http::status::ok);
  EXPECT_EQ(std::string(single[http::field::content_type]), "image/jpeg");
  EXPECT_EQ(single.body(), "frame-30");
  EXPECT_GE(server_->preview_frames_sent(), 4u);
}

TEST_F(CartConsole, AStalledViewerDoesNotBlockPublishPreview) {
  StartServer();
  const std::string cookie = Login();
  tcp::socket stalled_socket = Connect();
  const int small = 4096;
  ::setsockopt(stalled_socket.native_handle(), SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  MjpegReader stalled = OpenPreview(std::move(stalled_socket), Host(), cookie);
  for (int i = 0; i < 100 && server_->viewers() < 1; ++i) std::this_thread::sleep_for(5ms);
  // Far more than the socket buffers hold; the stalled viewer never reads.
  const std::string big(std::size_t{512} * 1024, 'j');
  for (int i = 0; i < 100; ++i)
    server_->PublishPreview(std::make_shared<const std::string>(big + std::to_string(i)));
  server_->PublishPreview(std::make_shared<const std::string>("newest"));
  // Another viewer still gets the newest frame, and the JSON API still answers.
  MjpegReader live = OpenPreview(Connect(), Host(), cookie);
  live.Head();
  EXPECT_EQ(live.Part(), "newest");
  auto w = HelloWs(cookie);
  ASSERT_NE(w, nullptr);
}

TEST_F(CartConsole, StopWithOpenConnectionsReturnsAndReportsClientsGone) {
  StartServer();
  const std::string cookie = Login();
  auto w = HelloWs(cookie);
  ASSERT_NE(w, nullptr);
  MjpegReader viewer = OpenPreview(Connect(), Host(), cookie);
  tcp::socket idle = Connect();  // an HTTP connection that never sends a request
  for (int i = 0; i < 100 && server_->viewers() < 1; ++i) std::this_thread::sleep_for(5ms);
  server_->Stop();
  EXPECT_EQ(handler_.gone.load(), 1);
  beast::error_code ec;
  w->buffer.consume(w->buffer.size());
  w->ws.read(w->buffer, ec);
  EXPECT_TRUE(ec);  // the connection is gone
}

// ---------------------------------------------------------------- TLS

class CartConsoleTls : public CartConsole {
 protected:
  void SetUp() override {
    CartConsole::SetUp();
    opt_.tls_cert = (dir_ / "cert.pem").string();
    opt_.tls_key = (dir_ / "key.pem").string();
    const std::string cmd =
        "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=127.0.0.1 "
        "-keyout '" +
        opt_.tls_key + "' -out '" + opt_.tls_cert + "' >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    client_ctx_.set_verify_mode(ssl::verify_peer);
    client_ctx_.load_verify_file(opt_.tls_cert);
  }

  beast::ssl_stream<tcp::socket> TlsConnect() {
    beast::ssl_stream<tcp::socket> s(Connect(), client_ctx_);
    s.handshake(ssl::stream_base::client);
    return s;
  }

  http::response<http::string_body> TlsFetch(const std::string& target,
                                             const std::string& cookie = "") {
    auto s = TlsConnect();
    http::request<http::string_body> req{http::verb::get, target, 11};
    req.set(http::field::host, Host());
    if (!cookie.empty()) req.set(http::field::cookie, cookie);
    http::write(s, req);
    beast::flat_buffer b;
    http::response<http::string_body> res;
    http::read(s, b, res);
    return res;
  }

  ssl::context client_ctx_{ssl::context::tls_client};
};

TEST_F(CartConsoleTls, ServesTheSameOverTls) {
  StartServer();
  EXPECT_TRUE(server_->tls());
  EXPECT_EQ(server_->url(), "https://" + Host() + "/");
  EXPECT_EQ(TlsFetch("/healthz").body(), "ok");
  EXPECT_EQ(TlsFetch("/").result(), http::status::unauthorized);
  auto login = TlsFetch("/login?token=" + Token());
  ASSERT_EQ(login.result(), http::status::see_other);
  const std::string set = std::string(login[http::field::set_cookie]);
  EXPECT_NE(set.find("; Secure"), std::string::npos) << set;
  EXPECT_NE(set.find("; HttpOnly"), std::string::npos) << set;
  const std::string cookie = set.substr(0, set.find(';'));
  EXPECT_EQ(TlsFetch("/", cookie).result(), http::status::ok);

  websocket::stream<beast::ssl_stream<tcp::socket>> ws(TlsConnect());
  ws.set_option(websocket::stream_base::decorator([&](websocket::request_type& req) {
    req.set(http::field::cookie, cookie);
    req.set(http::field::origin, "https://" + Host());
  }));
  ws.handshake(Host(), "/ws");
  ws.text(true);
  ws.write(net::buffer(std::string(R"({"id":"4","hello":{"version":"API_VERSION_CURRENT"}})")));
  beast::flat_buffer b;
  ws.read(b);
  const pb::ServerMessage m = ParseServerMessage(beast::buffers_to_string(b.data()));
  EXPECT_EQ(m.reply().id(), 4u);
  EXPECT_EQ(m.reply().hello().cart_name(), "test-cart");
  ws.close(websocket::close_code::normal);
}

TEST_F(CartConsoleTls, AKeyWithoutItsCertificateIsRefused) {
  opt_.tls_cert = (dir_ / "missing.pem").string();
  auto s = ConsoleServer::Start(opt_, handler_, SteadyClock::Instance());
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("console.tls_cert"), std::string::npos)
      << s.status().message();
}

}  // namespace
}  // namespace soi::cart::console
