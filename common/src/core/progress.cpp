#include "soi/common/core/progress.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace soi {

ProgressOutput ProgressOutput::Stderr() {
  ProgressOutput out;
  out.write = [](std::string_view s) {
    // Best effort: a progress line lost on stderr is no error.
    static_cast<void>(std::fwrite(s.data(), 1, s.size(), stderr));
    std::fflush(stderr);
  };
  const char* term = std::getenv("TERM");
  out.terminal = isatty(STDERR_FILENO) == 1 && !(term && std::strcmp(term, "dumb") == 0);
  if (const char* cols = std::getenv("COLUMNS")) {
    const int c = std::atoi(cols);
    if (c >= 20 && c <= 1000) out.width = c;
  }
  return out;
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<std::int64_t>(std::llround(seconds));
  if (s < 60) return fmt::format("{} s", s);
  if (s < 3600) return fmt::format("{} min {:02} s", s / 60, s % 60);
  return fmt::format("{} h {:02} min", s / 3600, (s % 3600) / 60);
}

std::string FormatRate(double per_second) {
  if (!std::isfinite(per_second) || per_second < 0) return "?/s";
  if (per_second >= 9.95) return fmt::format("{}/s", std::llround(per_second));
  if (per_second >= 0.995) return fmt::format("{:.1f}/s", per_second);
  return fmt::format("{:.2g}/s", per_second);
}

ProgressReporter::ProgressReporter(std::string label, std::int64_t total, ProgressOutput output,
                                   Clock& clock, ProgressOptions options)
    : label_(std::move(label)),
      total_(std::max<std::int64_t>(total, 0)),
      output_(std::move(output)),
      clock_(clock),
      options_(std::move(options)),
      start_ns_(clock.NowNs()),
      next_report_ns_(start_ns_ +
                      (output_.terminal ? options_.bar_interval_ns : options_.line_interval_ns)) {}

ProgressReporter::~ProgressReporter() {
  Finish();
}

void ProgressReporter::Add(std::int64_t n) {
  done_.fetch_add(n, std::memory_order_relaxed);
  MaybeReport();
}

void ProgressReporter::Set(std::int64_t done) {
  done_.store(done, std::memory_order_relaxed);
  MaybeReport();
}

void ProgressReporter::MaybeReport() {
  const std::int64_t now = clock_.NowNs();
  // Cheap test first, so that a hot loop of Adds costs one clock read and one atomic load.
  std::int64_t due = next_report_ns_.load(std::memory_order_relaxed);
  if (now < due || finished_.load(std::memory_order_relaxed)) return;
  const std::int64_t interval =
      output_.terminal ? options_.bar_interval_ns : options_.line_interval_ns;
  // Exactly one thread wins the right to write this report.
  if (!next_report_ns_.compare_exchange_strong(due, now + interval)) return;
  std::lock_guard lock(write_mu_);
  if (finished_.load()) return;
  const std::int64_t done = done_.load(std::memory_order_relaxed);
  if (output_.terminal) {
    output_.write("\r" + BarLine(done, now) + "\x1b[K");
    bar_drawn_ = true;
  } else {
    output_.write(Text(done, now) + "\n");
  }
}

std::string ProgressReporter::Text(std::int64_t done, std::int64_t now) const {
  const double elapsed = static_cast<double>(now - start_ns_) * 1e-9;
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  std::string text = label_ + ": ";
  if (total_ > 0) {
    const double fraction = std::min(1.0, static_cast<double>(done) / static_cast<double>(total_));
    text += fmt::format("{}/{} ({}%)", done, total_, static_cast<int>(fraction * 100.0));
  } else {
    text += fmt::format("{}", done);
  }
  if (elapsed > 0) text += ", " + FormatRate(rate);
  if (total_ > 0 && rate > 0 && done < total_) {
    text += ", ETA " + FormatDuration(static_cast<double>(total_ - done) / rate);
  }
  return text;
}

std::string ProgressReporter::BarLine(std::int64_t done, std::int64_t now) const {
  std::string text = Text(done, now);
  if (total_ <= 0) return text;
  // "label [=====>      ] rest": the bar takes what the text leaves of the line.
  const auto colon = text.find(": ");
  const std::string head = text.substr(0, colon);
  const std::string rest = text.substr(colon + 2);
  const int bar = std::min(40, output_.width - static_cast<int>(text.size()) - 5);
  if (bar < 10) return text;
  const double fraction = std::min(1.0, static_cast<double>(done) / static_cast<double>(total_));
  const int filled = static_cast<int>(fraction * bar);
  std::string cells(static_cast<std::size_t>(bar), ' ');
  std::fill_n(cells.begin(), filled, '=');
  if (filled < bar) cells[static_cast<std::size_t>(filled)] = '>';
  return head + " [" + cells + "] " + rest;
}

std::string ProgressReporter::StatusText() const {
  return Text(done_.load(std::memory_order_relaxed), clock_.NowNs());
}

void ProgressReporter::Finish() {
  std::lock_guard lock(write_mu_);
  if (finished_.exchange(true)) return;
  const std::int64_t now = clock_.NowNs();
  const std::int64_t done = done_.load();
  const double elapsed = static_cast<double>(now - start_ns_) * 1e-9;
  std::string line = label_ + ": ";
  const std::string unit = options_.unit.empty() ? "" : " " + options_.unit;
  if (total_ > 0 && done != total_) {
    line += fmt::format("stopped at {}/{}{}", done, total_, unit);
  } else {
    line += fmt::format("{}{} done", done, unit);
  }
  line += " in " + FormatDuration(elapsed);
  if (elapsed > 0) line += ", " + FormatRate(static_cast<double>(done) / elapsed);
  output_.write((output_.terminal && bar_drawn_ ? "\r\x1b[K" : "") + line + "\n");
}

}  // namespace soi
