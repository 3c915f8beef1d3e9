// Progress of long operations (docs/architecture.md, "Tests, benchmarks, reports"). On a terminal:
// one bar with count, rate and ETA, redrawn in place at most ~10 times a second. Otherwise (a log
// file, CI): plain lines at a coarse interval, "compress: 1200/5000 (24%), 310/s, ETA 12 s".
// Finish() writes a summary.
//
//   soi::ProgressReporter progress("compress", nodes.size());
//   for (...) { ...; progress.Add(); }
//   progress.Finish();
//
// Rate and ETA use the average rate since the reporter started (steady, and exact under a fake
// clock in tests).
//
// Thread-safe: Add and Set may be called from many threads at once; writes to the output are
// serialised. The clock and the output must outlive the reporter.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>

#include "soi/common/core/clock.hpp"

namespace soi {

// Where progress goes: a writer and whether it is an interactive terminal (which selects the
// redrawn bar).
struct ProgressOutput {
  std::function<void(std::string_view)> write;
  bool terminal = false;
  int width = 80;  // terminal columns, for the bar

  // stderr; terminal when isatty(2) and TERM is not "dumb"; width from COLUMNS when set.
  static ProgressOutput Stderr();
};

struct ProgressOptions {
  // Least time between two redraws of the bar (terminal) and between two lines (otherwise).
  std::int64_t bar_interval_ns = 100 * kNanosPerMilli;
  std::int64_t line_interval_ns = 5 * kNanosPerSecond;
  std::string unit;  // shown after counts in the summary ("frames"); empty for none
};

// Formats a duration as "12 s", "3 min 05 s" or "2 h 07 min", and a rate as "310/s", "3.1/s",
// "0.42/s".
std::string FormatDuration(double seconds);
std::string FormatRate(double per_second);

class ProgressReporter {
 public:
  // `total` = 0 means the total is unknown: counts and rate are shown, no percentage or ETA.
  ProgressReporter(std::string label, std::int64_t total,
                   ProgressOutput output = ProgressOutput::Stderr(),
                   Clock& clock = SteadyClock::Instance(), ProgressOptions options = {});
  ~ProgressReporter();  // Finish() if it was not called
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  void Add(std::int64_t n = 1);
  void Set(std::int64_t done);  // absolute count, for operations that know where they are
  // Writes the final summary ("compress: 5000/5000 done in 16 s, 310/s") once; later calls
  // and later Adds write nothing.
  void Finish();

  std::int64_t done() const { return done_.load(std::memory_order_relaxed); }
  std::int64_t total() const { return total_; }
  // The status text now, without bar or line ending (also used for the plain lines).
  std::string StatusText() const;

 private:
  void MaybeReport();
  std::string BarLine(std::int64_t done, std::int64_t now) const;
  std::string Text(std::int64_t done, std::int64_t now) const;

  const std::string label_;
  const std::int64_t total_;
  ProgressOutput output_;
  Clock& clock_;
  const ProgressOptions options_;
  const std::int64_t start_ns_;
  std::atomic<std::int64_t> done_{0};
  std::atomic<std::int64_t> next_report_ns_;
  std::atomic<bool> finished_{false};
  std::mutex write_mu_;
  bool bar_drawn_ = false;  // guarded by write_mu_
};

}  // namespace soi
