#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "soi/common/core/log.hpp"

namespace soi {
namespace {

class LogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sink_ = std::make_shared<spdlog::sinks::ostream_sink_mt>(out_);
    AddLogSink(sink_);
  }
  void TearDown() override {
    RemoveLogSink(sink_);
    ASSERT_TRUE(ConfigureLogging(LogConfig{}).ok());
  }
  std::ostringstream out_;
  spdlog::sink_ptr sink_;
};

TEST_F(LogTest, LevelPatternAndModuleNames) {
  LogConfig config;
  config.level = "warn";
  config.module_levels["cart.motion"] = "debug";
  config.pattern = "%l [%n] %v";
  config.console = false;
  ASSERT_TRUE(ConfigureLogging(config).ok());
  auto motion = GetLogger("cart.motion");
  auto codec = GetLogger("host.codec");
  EXPECT_EQ(GetLogger("cart.motion"), motion) << "one logger per module";
  motion->debug("ramp {}", 3);
  codec->info("hidden");
  codec->warn("slow node {}", 7);
  EXPECT_EQ(out_.str(), "debug [cart.motion] ramp 3\nwarning [host.codec] slow node 7\n");
}

TEST_F(LogTest, BadLevelIsRejectedAndNamed) {
  LogConfig config;
  config.level = "loud";
  const Status s = ConfigureLogging(config);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("'loud'"), std::string::npos) << s.message();

  config.level = "info";
  config.module_levels["cart"] = "verbose";
  const Status m = ConfigureLogging(config);
  EXPECT_NE(m.message().find("module_levels.cart"), std::string::npos) << m.message();
  EXPECT_EQ(*ParseLogLevel("WARNING"), spdlog::level::warn);
}

TEST_F(LogTest, FileSink) {
  const std::string path = testing::TempDir() + "/soi_log_test.log";
  static_cast<void>(std::remove(path.c_str()));  // a leftover file is harmless
  LogConfig config;
  config.console = false;
  config.file_path = path;
  config.pattern = "%v";
  ASSERT_TRUE(ConfigureLogging(config).ok());
  GetLogger("dataset")->info("segment {} sealed", 2);
  GetLogger("dataset")->flush();
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "segment 2 sealed");

  // A regular file where a directory should be: the sink cannot be opened.
  config.file_path = path + "/inner.log";
  const Status s = ConfigureLogging(config);
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find(config.file_path), std::string::npos) << s.message();
}

}  // namespace
}  // namespace soi
