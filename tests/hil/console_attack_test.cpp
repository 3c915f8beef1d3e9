// The operator console under attack on loopback: soi-cartd (its console on) against soi-sim in
// real time. An operator's console session is open before each attack; during the attack the
// cart drives by teleop and the operator presses E-STOP over that session, and each press is
// timed to the drive (the simulator's record of the write that stopped the wheels). The attacks:
// a brute force of the access token, cross-site requests, slowloris (headers that never end),
// oversized and fragmented WebSocket messages, and more idle sockets than the console takes.
// The figures (attempts let through per minute, what was refused, e-stop times) are printed and
// written to SOI_ATTACK_OUT (docs/console.md, "Under attack"). On this loaded two-core machine
// the test asserts every e-stop reached the drive within 500 ms, as the other process-level
// e-stop test does; the 50 ms goal is reported (CartdLockstep asserts it in simulator time).
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cartd_harness.hpp"

namespace soi::cart::hil {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

constexpr int kLoginRatePerMinute = 10;
constexpr int kMaxConnections = 64;
constexpr double kIdleTimeoutS = 3;
constexpr int kEstopsPerAttack = 3;

std::string Json(const pb::Request& r) {
  std::string json;
  EXPECT_TRUE(google::protobuf::util::MessageToJsonString(r, &json).ok());
  return json;
}

void ReceiveTimeout(tcp::socket& s, std::chrono::milliseconds t) {
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(t.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((t.count() % 1000) * 1000);
  ::setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
}

class ConsoleAttack : public ::testing::Test, protected CartdHarness {
 protected:
  void SetUp() override {
    Open("console-attack");
    extra_config_ =
        "console: {port: 0, login_rate_per_minute: " + std::to_string(kLoginRatePerMinute) +
        ", max_connections: " + std::to_string(kMaxConnections) +
        ", idle_timeout_s: " + std::to_string(kIdleTimeoutS) + "}\n";
    ASSERT_NO_FATAL_FAILURE(Start());
    // "console: http://127.0.0.1:PORT/login?token=TOKEN (a new access token; ...)"
    std::ifstream log(Path("cartd.log"));
    std::stringstream ss;
    ss << log.rdbuf();
    std::smatch m;
    const std::string text = ss.str();
    ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(127\.0\.0\.1:(\d+)/login\?token=(\w+))")))
        << "no console login URL in " << Path("cartd.log");
    port_ = static_cast<unsigned short>(std::stoi(m[1]));
    token_ = m[2];
    // One login for the whole test: the limit counts every attempt from an address, and the
    // brute force (last) uses up the minute's.
    cookie_ = Login();
    ::signal(SIGPIPE, SIG_IGN);  // writes to the sockets the console closed fail, not kill
    AcquireAndEnable();
  }
  void TearDown() override {
    StopTeleop();
    operator_.reset();
    Close(HasFailure());
  }

  std::string Host() const { return "127.0.0.1:" + std::to_string(port_); }
  std::string Origin() const { return "http://" + Host(); }

  tcp::socket Connect() {
    tcp::socket s(ioc_);
    s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port_));
    ReceiveTimeout(s, 5s);
    return s;
  }

  // One request on a fresh connection; the response's status (0 when the connection failed).
  int Fetch(const std::string& target, std::string* set_cookie = nullptr) {
    try {
      tcp::socket s = Connect();
      http::request<http::empty_body> req{http::verb::get, target, 11};
      req.set(http::field::host, Host());
      http::write(s, req);
      beast::flat_buffer b;
      http::response<http::string_body> res;
      http::read(s, b, res);
      if (set_cookie) *set_cookie = std::string(res[http::field::set_cookie]);
      return res.result_int();
    } catch (const std::exception&) {
      return 0;
    }
  }

  std::string Login() {
    std::string set;
    EXPECT_EQ(Fetch("/login?token=" + token_, &set), 303);
    return set.substr(0, set.find(';'));
  }

  using Ws = websocket::stream<tcp::socket>;
  // A WebSocket session with `origin`; null when the upgrade was refused.
  std::unique_ptr<Ws> OpenWs(const std::string& cookie, const std::string& origin) {
    auto ws = std::make_unique<Ws>(Connect());
    ws->set_option(websocket::stream_base::decorator([cookie, origin](websocket::request_type& r) {
      r.set(http::field::cookie, cookie);
      r.set(http::field::origin, origin);
    }));
    beast::error_code ec;
    ws->handshake(Host(), "/ws", ec);
    if (ec) return nullptr;
    return ws;
  }

  // The operator's console: logged in, its WebSocket open and greeted, before the attack.
  void OpenOperator() {
    operator_ = OpenWs(cookie_, Origin());
    ASSERT_TRUE(operator_) << "the operator's console did not open";
    pb::Request hello;
    hello.set_id(1);
    hello.mutable_hello()->set_version(pb::API_VERSION_CURRENT);
    hello.mutable_hello()->set_client_name("operator");
    operator_->text(true);
    operator_->write(net::buffer(Json(hello)));
  }

  // Teleop through the API (the harness's client holds control), as in the campaign.
  void StartTeleop() {
    stop_teleop_ = false;
    teleop_ = std::thread([this] {
      while (!stop_teleop_) {
        {
          std::lock_guard lock(api_mu_);
          (void)api_->Call(CreepForward(++sequence_));
        }
        std::this_thread::sleep_for(100ms);
      }
    });
  }
  void StopTeleop() {
    stop_teleop_ = true;
    if (teleop_.joinable()) teleop_.join();
  }

  // Re-arm, enable, drive until the wheels turn, press E-STOP on the operator's console: the
  // milliseconds (simulator time) from the press to the drive's stop; -1 if none came in 2 s.
  double EstopToDriveMs() {
    {
      std::lock_guard lock(api_mu_);
      pb::Request rearm;
      rearm.mutable_rearm();
      (void)api_->Call(rearm);
      pb::Request en;
      en.mutable_enable();
      EXPECT_TRUE(api_->Call(en).ok());
    }
    StartTeleop();
    EXPECT_TRUE(WaitWheelsTurning(10s)) << "teleop did not turn the wheels";
    const auto pressed = simc_->Now();
    EXPECT_TRUE(pressed.ok());
    pb::Request estop;
    estop.set_id(++ws_id_);
    estop.mutable_estop()->set_reason("console e-stop under attack");
    operator_->write(net::buffer(Json(estop)));
    double ms = -1;
    const auto until = std::chrono::steady_clock::now() + 2s;
    while (std::chrono::steady_clock::now() < until) {
      auto t = simc_->TruthNow();
      if (t.ok() && t->drive_stop_command_ns > *pressed) {
        ms = static_cast<double>(t->drive_stop_command_ns - *pressed) * 1e-6;
        break;
      }
      std::this_thread::sleep_for(1ms);
    }
    StopTeleop();
    return ms;
  }

  // Runs `attack` in a thread (it loops until `stop` is set) while the operator presses
  // E-STOP kEstopsPerAttack times; records the figures under `name`.
  void UnderAttack(const std::string& name, const std::function<void(std::atomic<bool>&)>& attack) {
    ASSERT_NO_FATAL_FAILURE(OpenOperator());
    std::atomic<bool> stop{false};
    std::thread t([&] { attack(stop); });
    std::this_thread::sleep_for(500ms);  // the attack under way first
    std::vector<double> ms;
    for (int i = 0; i < kEstopsPerAttack; ++i) ms.push_back(EstopToDriveMs());
    stop = true;
    t.join();
    operator_.reset();
    const double worst = *std::max_element(ms.begin(), ms.end());
    const bool all = std::none_of(ms.begin(), ms.end(), [](double v) { return v < 0; });
    std::ostringstream each;
    for (std::size_t i = 0; i < ms.size(); ++i)
      each << (i ? ", " : "") << std::setprecision(3) << ms[i];
    std::printf("%-22s e-stop to drive: %s ms (worst %.1f; goal 50 ms %s)\n", name.c_str(),
                each.str().c_str(), worst, all && worst <= 50 ? "met" : "missed");
    EXPECT_TRUE(all) << name << ": an e-stop did not reach the drive within 2 s";
    EXPECT_LE(worst, 500.0) << name;
    figures_[name]["estop_ms"] = ms;
    figures_[name]["estop_worst_ms"] = worst;
  }

  void WriteFigures() {
    const char* out = std::getenv("SOI_ATTACK_OUT");
    if (out == nullptr || *out == '\0') return;
    std::ofstream(out) << figures_.dump(2) << "\n";
  }

  net::io_context ioc_;
  unsigned short port_ = 0;
  std::string token_;
  std::string cookie_;
  std::unique_ptr<Ws> operator_;
  std::mutex api_mu_;
  std::thread teleop_;
  std::atomic<bool> stop_teleop_{false};
  std::uint64_t sequence_ = 0;
  std::uint64_t ws_id_ = 1;
  nlohmann::json figures_;
};

TEST_F(ConsoleAttack, TheEstopGetsThroughEveryAttackAndEachIsRefused) {
  // Baseline: no attack.
  UnderAttack("none", [](std::atomic<bool>& stop) {
    while (!stop) std::this_thread::sleep_for(10ms);
  });

  // Cross-site: a page elsewhere with the operator's cookie tries the WebSocket.
  std::atomic<int> cross_refused{0}, cross_opened{0};
  const std::string cookie = cookie_;
  UnderAttack("cross-site requests", [&](std::atomic<bool>& stop) {
    while (!stop) {
      if (OpenWs(cookie, "http://evil.example")) {
        ++cross_opened;
      } else {
        ++cross_refused;
      }
      std::this_thread::sleep_for(5ms);
    }
  });
  std::printf("cross-site requests: %d refused, %d opened\n", cross_refused.load(),
              cross_opened.load());
  figures_["cross-site requests"]["refused"] = cross_refused.load();
  EXPECT_GT(cross_refused.load(), 0);
  EXPECT_EQ(cross_opened.load(), 0);

  // Slowloris: connections that send a header a byte at a time and never end it; held past the
  // idle timeout, then each is looked at: closed by the console, or still open.
  std::atomic<int> slow_open{0}, slow_closed{0};
  UnderAttack("slowloris", [&](std::atomic<bool>& stop) {
    std::vector<tcp::socket> socks;
    for (int i = 0; i < kMaxConnections / 2; ++i) {
      socks.push_back(Connect());
      net::write(socks.back(), net::buffer(std::string("GET / HTTP/1.1\r\nHost: x\r\n")));
    }
    slow_open = static_cast<int>(socks.size());
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(static_cast<int>(kIdleTimeoutS * 1000) + 1000);
    while (!stop || std::chrono::steady_clock::now() < until) {
      for (tcp::socket& sock : socks) {
        beast::error_code ec;
        net::write(sock, net::buffer(std::string("X")), ec);
      }
      std::this_thread::sleep_for(200ms);
    }
    for (tcp::socket& sock : socks) {
      ReceiveTimeout(sock, 100ms);
      char c;
      const ssize_t n = ::recv(sock.native_handle(), &c, 1, 0);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) ++slow_closed;
    }
  });
  std::printf("slowloris: %d slow connections, %d closed by the console (idle timeout %.0f s)\n",
              slow_open.load(), slow_closed.load(), kIdleTimeoutS);
  figures_["slowloris"]["connections"] = slow_open.load();
  figures_["slowloris"]["closed"] = slow_closed.load();
  EXPECT_EQ(slow_closed.load(), slow_open.load()) << "slow headers must time out";

  // Oversized (1 MiB, beyond max_message_bytes) and fragmented (8-byte frames) messages.
  std::atomic<int> big_tries{0}, big_answered{0}, big_closed{0}, fragmented_answered{0},
      fragmented_tries{0};
  UnderAttack("oversized and fragmented", [&](std::atomic<bool>& stop) {
    const std::string login = cookie_;
    while (!stop) {
      if (auto ws = OpenWs(login, Origin())) {
        // The console closes with 1009 once the header announces too much; a write still
        // under way then ends in a reset. Either way nothing is answered.
        ++big_tries;
        ws->text(true);
        beast::error_code ec;
        ws->write(net::buffer(std::string(1 << 20, 'x')), ec);
        beast::flat_buffer b;
        ws->read(b, ec);
        if (!ec) ++big_answered;
        if (ec == websocket::error::closed && ws->reason().code == 1009) ++big_closed;
      }
      if (auto ws = OpenWs(login, Origin())) {
        ++fragmented_tries;
        pb::Request status;
        status.set_id(9);
        status.mutable_get_status();
        const std::string msg = Json(status);
        ws->text(true);
        ws->auto_fragment(true);
        ws->write_buffer_bytes(8);  // Beast's smallest: 8-byte frames
        beast::error_code ec;
        ws->write(net::buffer(msg), ec);
        beast::flat_buffer b;
        ws->read(b, ec);
        if (!ec) ++fragmented_answered;
      }
      std::this_thread::sleep_for(20ms);
    }
  });
  std::printf(
      "oversized: %d sent, %d answered, %d closed with 1009 (the rest reset mid-write); "
      "fragmented: %d of %d answered\n",
      big_tries.load(), big_answered.load(), big_closed.load(), fragmented_answered.load(),
      fragmented_tries.load());
  figures_["oversized and fragmented"]["oversized_sent"] = big_tries.load();
  figures_["oversized and fragmented"]["oversized_closed_1009"] = big_closed.load();
  figures_["oversized and fragmented"]["fragmented_answered"] = fragmented_answered.load();
  EXPECT_GT(big_tries.load(), 0);
  EXPECT_EQ(big_answered.load(), 0);
  EXPECT_GT(fragmented_answered.load(), 0);

  // More idle sockets than the console takes: the open session is not among the refused.
  std::atomic<int> idle_open{0}, idle_refused{0};
  UnderAttack("idle sockets", [&](std::atomic<bool>& stop) {
    std::vector<tcp::socket> socks;
    for (int i = 0; i < kMaxConnections + 16; ++i) {
      beast::error_code ec;
      tcp::socket s(ioc_);
      s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port_), ec);
      if (!ec) socks.push_back(std::move(s));
    }
    idle_open = static_cast<int>(socks.size());
    // The ones beyond the limit are answered 503 (or closed) without a request: readable
    // within a second, all looked at together.
    std::vector<pollfd> fds;
    for (tcp::socket& sock : socks) fds.push_back({sock.native_handle(), POLLIN, 0});
    std::vector<bool> answered(fds.size(), false);
    const auto until = std::chrono::steady_clock::now() + 1s;
    while (std::chrono::steady_clock::now() < until) {
      if (::poll(fds.data(), fds.size(), 50) <= 0) continue;
      for (std::size_t i = 0; i < fds.size(); ++i) {
        if (fds[i].revents != 0 && !answered[i]) {
          answered[i] = true;
          ++idle_refused;
          fds[i].events = 0;  // seen; poll no more
        }
        fds[i].revents = 0;
      }
    }
    while (!stop) std::this_thread::sleep_for(10ms);
  });
  std::printf("idle sockets: %d opened, %d answered and closed beyond the limit of %d\n",
              idle_open.load(), idle_refused.load(), kMaxConnections);
  figures_["idle sockets"]["opened"] = idle_open.load();
  figures_["idle sockets"]["refused"] = idle_refused.load();
  EXPECT_GE(idle_refused.load(), 16);
  // Token brute force (last: it uses up the minute's logins of the address, as it would an
  // operator's on the same network): wrong 64-hex tokens as fast as one client sends them.
  std::atomic<int> tried{0}, checked{0}, limited{0};
  const auto brute_start = std::chrono::steady_clock::now();
  UnderAttack("token brute force", [&](std::atomic<bool>& stop) {
    std::mt19937_64 rng(7);
    while (!stop) {
      char guess[65];
      std::snprintf(guess, sizeof guess, "%016llx%016llx%016llx%016llx",
                    static_cast<unsigned long long>(rng()), static_cast<unsigned long long>(rng()),
                    static_cast<unsigned long long>(rng()), static_cast<unsigned long long>(rng()));
      const int status = Fetch(std::string("/login?token=") + guess);
      ++tried;
      if (status == 401) ++checked;
      if (status == 429) ++limited;
    }
  });
  const double minutes =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - brute_start).count() / 60;
  std::printf(
      "token brute force: %d guesses in %.1f s (%.0f a second), %d checked against the "
      "token (the limit: %d a minute from one address, one the test's own login), %d "
      "refused unchecked (429)\n",
      tried.load(), minutes * 60, tried / (minutes * 60), checked.load(), kLoginRatePerMinute,
      limited.load());
  figures_["token brute force"]["guesses"] = tried.load();
  figures_["token brute force"]["seconds"] = minutes * 60;
  figures_["token brute force"]["checked"] = checked.load();
  EXPECT_GT(limited.load(), 0);
  // The minute's allowance less the test's own login; the rest refused unchecked.
  EXPECT_LE(checked.load(), kLoginRatePerMinute - 1);

  WriteFigures();
}

}  // namespace
}  // namespace soi::cart::hil
