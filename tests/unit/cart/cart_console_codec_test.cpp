// The console's pieces that need no socket: the JSON decoder and its close codes, the options
// parser, the token file and the embedded assets.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "soi/cart/api/api_session.hpp"
#include "soi/cart/console/assets.hpp"
#include "soi/cart/console/console_options.hpp"
#include "soi/cart/console/json_codec.hpp"

namespace soi::cart::console {
namespace {

namespace pb = ::soi::v1::cart;

TEST(CartConsoleCodec, DecodesARequestInProtobufJson) {
  const DecodeResult d = DecodeRequest(
      R"({"id":"12","drive":{"sequence":"3","linearMS":0.25,"deadman":true}})", true, 16384);
  ASSERT_TRUE(d.ok) << d.error;
  EXPECT_EQ(d.request.id(), 12u);
  EXPECT_EQ(d.request.drive().sequence(), 3u);
  EXPECT_DOUBLE_EQ(d.request.drive().linear_m_s(), 0.25);
  EXPECT_TRUE(d.request.drive().deadman());
  // The original field names are accepted too, and enums by name.
  const DecodeResult h = DecodeRequest(
      R"({"hello":{"version":"API_VERSION_CURRENT","client_name":"web"}})", true, 16384);
  ASSERT_TRUE(h.ok) << h.error;
  EXPECT_EQ(h.request.hello().version(), pb::API_VERSION_CURRENT);
  EXPECT_EQ(h.request.hello().client_name(), "web");
}

TEST(CartConsoleCodec, RefusesWhatIsNotARequest) {
  const DecodeResult unknown = DecodeRequest(R"({"id":1,"fly":{}})", true, 16384);
  EXPECT_FALSE(unknown.ok);
  EXPECT_EQ(unknown.close_code, kCloseInvalidPayload);
  EXPECT_NE(unknown.error.find("fly"), std::string::npos) << unknown.error;

  const DecodeResult broken = DecodeRequest(R"({"id":1,"getStatus":)", true, 16384);
  EXPECT_FALSE(broken.ok);
  EXPECT_EQ(broken.close_code, kCloseInvalidPayload);
  EXPECT_FALSE(broken.error.empty());

  const DecodeResult array = DecodeRequest("  [1]", true, 16384);
  EXPECT_EQ(array.close_code, kCloseInvalidPayload);
  EXPECT_NE(array.error.find("byte 2"), std::string::npos) << array.error;

  const DecodeResult wrong_type = DecodeRequest(R"({"drive":{"linearMS":"fast"}})", true, 16384);
  EXPECT_EQ(wrong_type.close_code, kCloseInvalidPayload);

  const DecodeResult binary = DecodeRequest(R"({"id":1})", false, 16384);
  EXPECT_EQ(binary.close_code, kCloseUnsupportedData);

  const DecodeResult big = DecodeRequest(std::string(200, ' ') + "{}", true, 100);
  EXPECT_EQ(big.close_code, kCloseTooBig);
  EXPECT_NE(big.error.find("202 bytes"), std::string::npos) << big.error;
}

TEST(CartConsoleCodec, EncodesServerMessagesWithCamelCaseNamesAndEnumNames) {
  pb::ServerMessage m;
  m.mutable_reply()->set_id(7);
  m.mutable_reply()->mutable_status()->set_safety(pb::SAFETY_STATE_ESTOP_LATCHED);
  m.mutable_reply()->mutable_status()->set_time_ns(123);
  const std::string json = EncodeServerMessage(m);
  EXPECT_NE(json.find(R"("id":"7")"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("safety":"SAFETY_STATE_ESTOP_LATCHED")"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("timeNs":"123")"), std::string::npos) << json;
}

TEST(CartConsoleCodec, CloseReasonsFitTheFrame) {
  EXPECT_EQ(CloseReason("short"), "short");
  const std::string long_text(300, 'x');
  EXPECT_EQ(CloseReason(long_text).size(), 123u);
  // Never cuts a UTF-8 sequence in half.
  std::string utf8(122, 'a');
  utf8 += "\xc3\xa9\xc3\xa9";
  EXPECT_EQ(CloseReason(utf8).size(), 122u);
}

class CountingHandler : public api::ApiHandler {
 public:
  void HandleRequest(const api::ClientInfo&, const pb::Request&, pb::Reply*) override {
    ++requests;
  }
  pb::Status CurrentStatus() override { return {}; }
  pb::HelloReply Describe() override { return {}; }
  void ClientGone(const api::ClientInfo&) override { ++gone; }
  int requests = 0, gone = 0;
};

// The per-client protocol both servers share, on explicit times.
TEST(CartApiSession, RateLimitHelloSubscribeAndClose) {
  CountingHandler handler;
  api::SessionLimits limits;
  limits.rate_limit_hz = 1;
  limits.rate_burst = 2;
  api::ApiSession s(limits, handler);
  api::ApiSession other(limits, handler);
  EXPECT_NE(s.info().id, other.info().id);
  pb::Request get;
  get.set_id(4);
  get.mutable_get_status();
  EXPECT_EQ(s.Handle(get, 1'000'000'000).reply().error().code(),
            pb::ERROR_CODE_FAILED_PRECONDITION);  // before Hello; took a token
  pb::Request hello;
  hello.mutable_hello()->set_version(pb::API_VERSION_CURRENT);
  EXPECT_EQ(s.Handle(hello, 1'000'000'000).reply().error().code(), pb::ERROR_CODE_NONE);
  EXPECT_EQ(s.Handle(get, 1'000'000'000).reply().error().code(), pb::ERROR_CODE_RATE_LIMITED);
  pb::Request estop;
  estop.mutable_estop();
  EXPECT_EQ(s.Handle(estop, 1'000'000'000).reply().error().code(), pb::ERROR_CODE_NONE);
  EXPECT_EQ(handler.requests, 1);
  // One token back a second later.
  const pb::ServerMessage r = s.Handle(get, 2'000'000'000);
  EXPECT_EQ(r.reply().id(), 4u);
  EXPECT_EQ(r.reply().error().code(), pb::ERROR_CODE_NONE);
  EXPECT_EQ(handler.requests, 2);

  pb::Request sub;
  sub.mutable_subscribe()->set_status_hz(2);
  sub.mutable_subscribe()->set_logs(true);
  EXPECT_EQ(s.Handle(sub, 5'000'000'000).reply().error().code(), pb::ERROR_CODE_NONE);
  EXPECT_TRUE(s.TakeStatusDue(5'000'000'000));
  EXPECT_FALSE(s.TakeStatusDue(5'400'000'000));
  EXPECT_TRUE(s.TakeStatusDue(5'500'000'000));
  pb::ServerMessage log;
  log.mutable_log();
  pb::ServerMessage event;
  event.mutable_event();
  EXPECT_TRUE(s.Wants(log));
  EXPECT_FALSE(s.Wants(event));

  s.Close();
  s.Close();
  EXPECT_EQ(handler.gone, 1);
  EXPECT_FALSE(s.Wants(log));
  EXPECT_FALSE(s.TakeStatusDue(9'000'000'000));
  EXPECT_EQ(s.Handle(get, 9'000'000'000).reply().error().code(),
            pb::ERROR_CODE_FAILED_PRECONDITION);
  EXPECT_EQ(handler.requests, 2);
}

TEST(CartConsoleOptions, ParsesAndValidates) {
  auto doc = config::Document::LoadString(
      "port: 0\ntoken_file: /x/t\nallowed_origins: [https://cart.local:8443]\n"
      "max_message_bytes: 4096\nlogin_rate_per_minute: 3\n",
      "console.yaml");
  ASSERT_TRUE(doc.ok());
  const ConsoleOptions o = ParseConsoleOptions(doc->root());
  ASSERT_TRUE(doc->ok()) << doc->status().ToString();
  EXPECT_EQ(o.port, 0);
  EXPECT_EQ(o.bind, "127.0.0.1");
  EXPECT_EQ(o.max_message_bytes, 4096u);
  EXPECT_EQ(o.login_rate_per_minute, 3);
  ASSERT_EQ(o.allowed_origins.size(), 1u);
  EXPECT_TRUE(o.Validate().ok());

  auto bad = config::Document::LoadString(
      "port: 70000\ntls_cert: c.pem\nallowed_origins: [cart.local]\nmax_clientz: 3\n",
      "console.yaml");
  ASSERT_TRUE(bad.ok());
  (void)ParseConsoleOptions(bad->root());
  const std::string errors = bad->status().message();
  EXPECT_NE(errors.find("port"), std::string::npos) << errors;
  EXPECT_NE(errors.find("tls_cert"), std::string::npos) << errors;
  EXPECT_NE(errors.find("allowed_origins[0]"), std::string::npos) << errors;
  EXPECT_NE(errors.find("max_clients"), std::string::npos) << errors;  // did you mean

  ConsoleOptions half;
  half.token_file = "t";
  half.tls_key = "k.pem";
  const Status s = half.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("tls_cert"), std::string::npos) << s.message();
}

class CartConsoleToken : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("cart-console-token-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(CartConsoleToken, CreatedWithMode0600AndReused) {
  const std::string path = (dir_ / "console-token").string();
  auto first = LoadOrCreateToken(path);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_TRUE(first->created);
  EXPECT_EQ(first->token.size(), 64u);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto second = LoadOrCreateToken(path);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_FALSE(second->created);
  EXPECT_EQ(second->token, first->token);
  // Another file gets another token.
  auto other = LoadOrCreateToken((dir_ / "other").string());
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->token, first->token);
}

TEST_F(CartConsoleToken, AWorldReadableFileIsRefused) {
  const std::string path = (dir_ / "console-token").string();
  std::ofstream(path) << std::string(64, 'a') << "\n";
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
  auto t = LoadOrCreateToken(path);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("0644"), std::string::npos) << t.status().message();
  EXPECT_NE(t.status().message().find("chmod 600"), std::string::npos) << t.status().message();
  ASSERT_EQ(::chmod(path.c_str(), 0600), 0);
  auto ok = LoadOrCreateToken(path);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->token, std::string(64, 'a'));
}

TEST_F(CartConsoleToken, AFileWithoutATokenIsRefused) {
  const std::string path = (dir_ / "console-token").string();
  std::ofstream(path) << "not a token\n";
  ASSERT_EQ(::chmod(path.c_str(), 0600), 0);
  EXPECT_FALSE(LoadOrCreateToken(path).ok());
}

TEST(CartConsoleTokenCompare, NeedsEqualNonEmptyStrings) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abcd"));
  EXPECT_FALSE(ConstantTimeEquals("", ""));
}

TEST(CartConsoleAssets, TheWebFolderIsEmbeddedWithContentTypes) {
  const EmbeddedFile* index = FindAsset("index.html");
  ASSERT_NE(index, nullptr);
  EXPECT_EQ(index->content_type, "text/html; charset=utf-8");
  EXPECT_NE(index->bytes.find("<html"), std::string_view::npos);
  ASSERT_NE(FindAsset("login.html"), nullptr);
  EXPECT_EQ(FindAsset("no-such-file.js"), nullptr);
  for (const EmbeddedFile& f : EmbeddedAssets()) {
    EXPECT_FALSE(f.content_type.empty()) << f.path;
    if (f.path.ends_with(".mjs") || f.path.ends_with(".js")) {
      EXPECT_EQ(f.content_type, "text/javascript; charset=utf-8") << f.path;
    }
    if (f.path.ends_with(".css")) {
      EXPECT_EQ(f.content_type, "text/css; charset=utf-8") << f.path;
    }
  }
}

}  // namespace
}  // namespace soi::cart::console
