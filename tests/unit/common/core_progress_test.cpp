#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

#include "soi/common/core/progress.hpp"

namespace soi {
namespace {

struct StringSink {
  std::string text;
  int writes = 0;
  ProgressOutput Output(bool terminal, int width = 100) {
    ProgressOutput out;
    out.write = [this](std::string_view s) {
      text += s;
      ++writes;
    };
    out.terminal = terminal;
    out.width = width;
    return out;
  }
};

TEST(ProgressFormat, DurationAndRate) {
  EXPECT_EQ(FormatDuration(12.4), "12 s");
  EXPECT_EQ(FormatDuration(185), "3 min 05 s");
  EXPECT_EQ(FormatDuration(7620), "2 h 07 min");
  EXPECT_EQ(FormatDuration(-1), "?");
  EXPECT_EQ(FormatRate(310.4), "310/s");
  EXPECT_EQ(FormatRate(31.04), "31/s");
  EXPECT_EQ(FormatRate(0.42), "0.42/s");
  EXPECT_EQ(FormatRate(3.14), "3.1/s");
}

TEST(Progress, PlainLinesAtCoarseIntervalWithRateAndEta) {
  ManualClock clock;
  StringSink sink;
  ProgressOptions options;
  options.line_interval_ns = 5 * kNanosPerSecond;
  ProgressReporter progress("compress", 5000, sink.Output(false), clock, options);
  // 310 items per second for 3.87 s: no line yet (interval 5 s).
  for (int i = 0; i < 1200; ++i) {
    clock.AdvanceBy(kNanosPerSecond / 310);
    progress.Add();
  }
  EXPECT_EQ(sink.writes, 0);
  clock.AdvanceTo(5 * kNanosPerSecond);
  progress.Add(350);  // 1550 in 5 s = 310/s, 3450 left = 11.1 s
  EXPECT_EQ(sink.text, "compress: 1550/5000 (31%), 310/s, ETA 11 s\n");
  // Within the next interval nothing more is written.
  clock.AdvanceBy(kNanosPerSecond);
  progress.Add();
  EXPECT_EQ(sink.writes, 1);
  progress.Set(5000);
  clock.AdvanceTo(10 * kNanosPerSecond);
  progress.Finish();
  EXPECT_EQ(sink.writes, 2);
  EXPECT_NE(sink.text.find("compress: 5000 done in 10 s, 500/s\n"), std::string::npos) << sink.text;
  progress.Add();
  progress.Finish();
  EXPECT_EQ(sink.writes, 2) << "nothing after Finish";
}

TEST(Progress, TerminalBarRedrawnInPlaceAtMostTenTimesASecond) {
  ManualClock clock;
  StringSink sink;
  ProgressReporter progress("bundle", 100, sink.Output(true, 100), clock);
  // 100 increments spread over one second: at most ~10 redraws.
  for (int i = 0; i < 100; ++i) {
    clock.AdvanceBy(kNanosPerSecond / 100);
    progress.Add();
  }
  EXPECT_GE(sink.writes, 9);
  EXPECT_LE(sink.writes, 11);
  EXPECT_EQ(sink.text.find('\n'), std::string::npos) << "the bar never starts a new line";
  const std::size_t last = sink.text.rfind('\r');
  ASSERT_NE(last, std::string::npos);
  const std::string bar = sink.text.substr(last);
  EXPECT_NE(bar.find("bundle ["), std::string::npos) << bar;
  EXPECT_NE(bar.find("==="), std::string::npos) << bar;
  EXPECT_NE(bar.find("/100 ("), std::string::npos) << bar;
  EXPECT_NE(bar.find("100/s"), std::string::npos) << bar;
  progress.Finish();
  const std::string summary = "\r\x1b[Kbundle: 100 done in 1 s, 100/s\n";
  ASSERT_GT(sink.text.size(), summary.size());
  EXPECT_EQ(sink.text.substr(sink.text.size() - summary.size()), summary);
}

TEST(Progress, UnknownTotalAndEarlyStop) {
  ManualClock clock;
  StringSink sink;
  {
    ProgressReporter progress("scan", 0, sink.Output(false), clock);
    clock.AdvanceTo(6 * kNanosPerSecond);
    progress.Add(60);
    EXPECT_EQ(sink.text, "scan: 60, 10/s\n");
  }  // destructor writes the summary
  EXPECT_NE(sink.text.find("scan: 60 done in 6 s, 10/s\n"), std::string::npos) << sink.text;

  StringSink stopped;
  ProgressOptions options;
  options.unit = "frames";
  ProgressReporter progress("capture", 10, stopped.Output(false), clock, options);
  progress.Add(4);
  clock.AdvanceBy(2 * kNanosPerSecond);
  progress.Finish();
  EXPECT_EQ(stopped.text, "capture: stopped at 4/10 frames in 2 s, 2.0/s\n");
}

TEST(Progress, ConcurrentAddsAreAllCounted) {
  ManualClock clock;
  StringSink sink;
  ProgressReporter progress("work", 40000, sink.Output(false), clock);
  std::vector<std::thread> threads;
  threads.reserve(4);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) progress.Add();
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(progress.done(), 40000);
  EXPECT_EQ(sink.writes, 0) << "time did not move, so no line is due";
}

}  // namespace
}  // namespace soi
