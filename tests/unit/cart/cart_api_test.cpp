// The control API's server and client in one process, with a handler that records what reaches
// it: the Hello handshake, size and rate limits, malformed packets, the status stream, events.
#include <gtest/gtest.h>
#include <sys/socket.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <thread>

#include "recording_api_handler.hpp"
#include "soi/cart/api/api_client.hpp"
#include "soi/cart/api/api_server.hpp"

namespace soi::cart::api {
namespace {

namespace pb = ::soi::v1::cart;
using namespace std::chrono_literals;

using testing::RecordingHandler;

class CartApi : public ::testing::Test {
 protected:
  void SetUp() override {
    opt_.socket_path = (std::filesystem::temp_directory_path() /
                        ("cart-api-" + std::to_string(getpid()) + "-" + std::to_string(++n_)))
                           .string();
    auto s = ApiServer::Start(opt_, handler_, SteadyClock::Instance());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(*s);
  }
  ApiServerOptions opt_;
  RecordingHandler handler_;
  std::unique_ptr<ApiServer> server_;
  static inline int n_ = 0;
};

TEST_F(CartApi, HelloThenRequests) {
  auto c = ApiClient::Connect(opt_.socket_path, "tester");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ((*c)->hello().cart_name(), "test-cart");
  auto s = (*c)->GetStatus();
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(handler_.last_client(), "tester");
}

TEST_F(CartApi, RequestsBeforeHelloAreRefused) {
  auto fd = ConnectSeqPacket(opt_.socket_path, "test");
  ASSERT_TRUE(fd.ok());
  pb::Request r;
  r.set_id(5);
  r.mutable_get_status();
  std::string bytes;
  r.SerializeToString(&bytes);
  ASSERT_TRUE(SendPacket(fd->get(), bytes).ok());
  auto p = ReceivePacket(fd->get(), kMaxServerMessageBytes);
  ASSERT_TRUE(p.ok());
  pb::ServerMessage m;
  ASSERT_TRUE(m.ParseFromArray(p->bytes.data(), static_cast<int>(p->bytes.size())));
  EXPECT_EQ(m.reply().id(), 5u);
  EXPECT_EQ(m.reply().error().code(), pb::ERROR_CODE_FAILED_PRECONDITION);
  EXPECT_EQ(handler_.requests.load(), 0);
}

TEST_F(CartApi, MalformedAndOversizedPacketsGetErrorsAndTheServerLives) {
  auto c = ApiClient::Connect(opt_.socket_path, "tester");
  ASSERT_TRUE(c.ok());
  auto bad = (*c)->SendBytes("\x08\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff");
  ASSERT_TRUE(bad.ok());
  EXPECT_EQ(bad->error().code(), pb::ERROR_CODE_MALFORMED);
  auto big = (*c)->SendBytes(std::string(kMaxRequestBytes + 100, '\x01'));
  ASSERT_TRUE(big.ok());
  EXPECT_EQ(big->error().code(), pb::ERROR_CODE_TOO_LARGE);
  EXPECT_TRUE((*c)->GetStatus().ok());
}

TEST_F(CartApi, WrongVersionIsRefused) {
  auto fd = ConnectSeqPacket(opt_.socket_path, "test");
  ASSERT_TRUE(fd.ok());
  pb::Request r;
  r.mutable_hello()->set_version(static_cast<pb::ApiVersion>(9));
  std::string bytes;
  r.SerializeToString(&bytes);
  ASSERT_TRUE(SendPacket(fd->get(), bytes).ok());
  auto p = ReceivePacket(fd->get(), kMaxServerMessageBytes);
  ASSERT_TRUE(p.ok());
  pb::ServerMessage m;
  ASSERT_TRUE(m.ParseFromArray(p->bytes.data(), static_cast<int>(p->bytes.size())));
  EXPECT_EQ(m.reply().error().code(), pb::ERROR_CODE_UNSUPPORTED);
}

TEST_F(CartApi, RateLimitRefusesFloodsButNeverTheEstop) {
  server_.reset();
  opt_.rate_limit_hz = 10;
  opt_.rate_burst = 5;
  SetUp();
  auto c = ApiClient::Connect(opt_.socket_path, "flood");  // Hello takes one token
  ASSERT_TRUE(c.ok());
  int limited = 0;
  for (int i = 0; i < 20; ++i) {
    pb::Request r;
    r.mutable_get_status();
    auto rep = (*c)->CallRaw(r);
    ASSERT_TRUE(rep.ok());
    limited += rep->error().code() == pb::ERROR_CODE_RATE_LIMITED;
  }
  EXPECT_GE(limited, 10);
  pb::Request e;
  e.mutable_estop();
  auto rep = (*c)->CallRaw(e);
  ASSERT_TRUE(rep.ok());
  EXPECT_EQ(rep->error().code(), pb::ERROR_CODE_NONE);
}

TEST_F(CartApi, StatusStreamAndEvents) {
  auto c = ApiClient::Connect(opt_.socket_path, "watcher");
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE((*c)->Subscribe(20, true, false).ok());
  pb::Event e;
  e.set_what("test-event");
  server_->PublishEvent(e);
  int statuses = 0, events = 0;
  const auto end = std::chrono::steady_clock::now() + 600ms;
  while (std::chrono::steady_clock::now() < end) {
    auto msgs = (*c)->TakeMessages(50ms);
    ASSERT_TRUE(msgs.ok());
    for (const auto& m : *msgs) {
      statuses += m.has_status();
      events += m.has_event() && m.event().what() == "test-event";
    }
  }
  EXPECT_GE(statuses, 5);
  EXPECT_LE(statuses, 20);
  EXPECT_EQ(events, 1);
}

TEST_F(CartApi, AbsurdStatusRatesAreRefused) {
  auto c = ApiClient::Connect(opt_.socket_path, "watcher");
  ASSERT_TRUE(c.ok());
  for (double hz : {1e-300, -1.0, 1e9, std::nan("")}) {
    pb::Request r;
    r.mutable_subscribe()->set_status_hz(hz);
    auto rep = (*c)->CallRaw(r);
    ASSERT_TRUE(rep.ok());
    EXPECT_EQ(rep->error().code(), pb::ERROR_CODE_INVALID_ARGUMENT) << hz;
  }
  EXPECT_TRUE((*c)->GetStatus().ok());
}

TEST_F(CartApi, ClientGoneIsReported) {
  {
    auto c = ApiClient::Connect(opt_.socket_path, "short");
    ASSERT_TRUE(c.ok());
  }
  for (int i = 0; i < 50 && handler_.gone.load() == 0; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(handler_.gone.load(), 1);
}

TEST_F(CartApi, ALiveSocketIsNotStolen) {
  ApiServerOptions o = opt_;
  RecordingHandler other;
  auto s = ApiServer::Start(o, other, SteadyClock::Instance());
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("in use"), std::string::npos) << s.status().message();
}

}  // namespace
}  // namespace soi::cart::api
