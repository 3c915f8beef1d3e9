// hal::GpioLines over libgpiod 1.6 (the character device's line requests and edge events).
#include "soi/cart/gpio/gpiod_lines.hpp"

#include <gpiod.h>
#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <filesystem>
#include <optional>
#include <vector>

#include "soi/cart/gpio/debouncer.hpp"

namespace soi::cart::gpio {

namespace {

using hal::InputLine;
using hal::OutputLine;

struct ChipCloser {
  void operator()(gpiod_chip* c) const { gpiod_chip_close(c); }
};
using ChipPtr = std::unique_ptr<gpiod_chip, ChipCloser>;

// A requested line; releasing it hands the line back to the kernel (closing its fd).
class LineRequest {
 public:
  LineRequest() = default;
  explicit LineRequest(gpiod_line* line) : line_(line) {}
  ~LineRequest() { Release(); }
  LineRequest(LineRequest&& o) noexcept : line_(std::exchange(o.line_, nullptr)) {}
  LineRequest& operator=(LineRequest&& o) noexcept {
    if (this != &o) {
      Release();
      line_ = std::exchange(o.line_, nullptr);
    }
    return *this;
  }
  gpiod_line* get() const { return line_; }
  explicit operator bool() const { return line_ != nullptr; }
  void Release() {
    if (line_) gpiod_line_release(line_);
    line_ = nullptr;
  }

 private:
  gpiod_line* line_ = nullptr;
};

std::string Str(const char* s) {
  return s ? std::string(s) : std::string();
}

std::int64_t MonotonicNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

// "gpiochip0 [pinctrl-bcm2711] 58 lines, gpiochip1 [...]", or a sentence when there are none.
std::string ListChips() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("gpiochip", 0) == 0) names.push_back(n);
  }
  if (names.empty()) return "no GPIO chips on this machine (no /dev/gpiochip*)";
  std::sort(names.begin(), names.end());
  std::string out = "chips here: ";
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) out += ", ";
    const std::string path = "/dev/" + names[i];
    ChipPtr c(gpiod_chip_open(path.c_str()));
    if (!c) {
      out += names[i] + " (cannot open: " + ErrnoText(errno) + ")";
      continue;
    }
    out += names[i] + " [" + Str(gpiod_chip_label(c.get())) + "] " +
           std::to_string(gpiod_chip_num_lines(c.get())) + " lines";
  }
  return out;
}

// "lines: 0 'ID_SDA', 1 'ID_SCL', 2 '' ..." (the first 64).
std::string ListLines(gpiod_chip* chip) {
  const unsigned n = gpiod_chip_num_lines(chip);
  std::string out = "lines: ";
  const unsigned shown = std::min(n, 64u);
  for (unsigned i = 0; i < shown; ++i) {
    if (i) out += ", ";
    gpiod_line* l = gpiod_chip_get_line(chip, i);
    out += std::to_string(i) + " '" + (l ? Str(gpiod_line_name(l)) : std::string()) + "'";
  }
  if (n > shown) out += " ... (" + std::to_string(n - shown) + " more)";
  if (n == 0) out += "none";
  return out;
}

int RequestFlags(const LineOptions& o) {
  int f = o.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  switch (o.bias) {
    case Bias::kAsIs: break;
    case Bias::kDisabled: f |= GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE; break;
    case Bias::kPullUp: f |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP; break;
    case Bias::kPullDown: f |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN; break;
  }
  return f;
}

constexpr std::array<InputLine, 3> kInputs = {InputLine::kEstop, InputLine::kBumperFront,
                                              InputLine::kBumperRear};
constexpr std::array<OutputLine, 3> kOutputs = {OutputLine::kStatusLed, OutputLine::kBeeper,
                                                OutputLine::kFiducialLights};

class GpiodLines final : public hal::GpioLines {
 public:
  GpiodLines(GpiodOptions options, Clock& clock) : o_(std::move(options)), clock_(clock) {
    for (std::size_t i = 0; i < 3; ++i)
      in_[i].debouncer = Debouncer(std::int64_t{o_.debounce_ms} * kNanosPerMilli);
  }
  ~GpiodLines() override { ReleaseAll(); }

  std::string name() const override { return "gpiod:" + o_.chip; }

  Result<bool> ReadInput(InputLine line) override {
    SOI_RETURN_IF_ERROR(RequireActive("read_input"));
    Input& in = in_[static_cast<std::size_t>(line)];
    if (!in.request) return NotWired("input", hal::InputLineName(line));
    // The debounced level, after taking in the edges queued so far, so a read never contradicts
    // the events (a change it settles is queued for WaitEvents).
    SOI_RETURN_IF_ERROR(WaitAndRead(0));
    SettleDebouncers();
    return in.debouncer.stable_level();
  }

  Status WriteOutput(OutputLine line, bool on) override {
    SOI_RETURN_IF_ERROR(RequireActive("write_output"));
    const Status s = Set(line, on);
    return s.ok() ? s : s.WithContext(name());
  }

  Status WaitEvents(std::int64_t timeout_ns, std::vector<hal::GpioEvent>* events) override {
    SOI_RETURN_IF_ERROR(RequireActive("wait_events"));
    SOI_RETURN_IF_ERROR(WaitAndRead(0));  // edges already queued, even with a zero timeout
    const std::int64_t deadline = clock_.NowNs() + std::max<std::int64_t>(timeout_ns, 0);
    const auto real_deadline = std::chrono::steady_clock::now() +
                               std::chrono::nanoseconds(std::max<std::int64_t>(timeout_ns, 0));
    for (;;) {
      const std::int64_t now = SettleDebouncers();
      if (!queued_.empty()) {
        events->insert(events->end(), queued_.begin(), queued_.end());
        queued_.clear();
        return Status::Ok();
      }
      const auto real_left = std::chrono::ceil<std::chrono::milliseconds>(
          real_deadline - std::chrono::steady_clock::now());
      if (now >= deadline || real_left.count() <= 0) return Status::Ok();
      // Sleep until an edge, the next debounce deadline or the timeout, whichever is first.
      std::int64_t wake = deadline;
      for (const Input& in : in_)
        if (auto d = in.debouncer.deadline_ns()) wake = std::min(wake, *d);
      const std::int64_t wait_ns = std::max<std::int64_t>(wake - now, 0);
      const int wait_ms = static_cast<int>(std::min<std::int64_t>(
          {(wait_ns + kNanosPerMilli - 1) / kNanosPerMilli, real_left.count(), 1000}));
      SOI_RETURN_IF_ERROR(WaitAndRead(wait_ms));
    }
  }

 protected:
  Status OnConfigure() override {
    SOI_RETURN_IF_ERROR(o_.Validate());
    chip_.reset(gpiod_chip_open_lookup(o_.chip.c_str()));
    if (!chip_) {
      const int err = errno;
      return Status(
          err == ENOENT || err == ENODEV ? StatusCode::kNotFound : StatusCode::kUnavailable,
          "cannot open chip '" + o_.chip + "' (" + ErrnoText(err) + "); " + ListChips());
    }
    std::vector<std::pair<std::string, unsigned>> taken;  // key, offset
    for (std::size_t i = 0; i < 3; ++i) {
      if (o_.inputs[i].configured) {
        SOI_ASSIGN_OR_RETURN(gpiod_line * l, Find(hal::InputLineName(kInputs[i]), o_.inputs[i]));
        SOI_RETURN_IF_ERROR(CheckUnique(hal::InputLineName(kInputs[i]), l, &taken));
        if (gpiod_line_request_both_edges_events_flags(l, o_.consumer.c_str(),
                                                       RequestFlags(o_.inputs[i])) != 0)
          return RequestFailed(hal::InputLineName(kInputs[i]), o_.inputs[i], l, errno);
        in_[i].request = LineRequest(l);
      }
      if (o_.outputs[i].configured) {
        SOI_ASSIGN_OR_RETURN(gpiod_line * l, Find(hal::OutputLineName(kOutputs[i]), o_.outputs[i]));
        SOI_RETURN_IF_ERROR(CheckUnique(hal::OutputLineName(kOutputs[i]), l, &taken));
        LineOptions flags = o_.outputs[i];
        flags.bias = Bias::kAsIs;
        if (gpiod_line_request_output_flags(l, o_.consumer.c_str(), RequestFlags(flags),
                                            o_.outputs[i].default_value ? 1 : 0) != 0)
          return RequestFailed(hal::OutputLineName(kOutputs[i]), o_.outputs[i], l, errno);
        out_[i] = LineRequest(l);
      }
    }
    return Status::Ok();
  }

  Status OnActivate() override {
    queued_.clear();
    // Edges from before Activate are history: drop them, then take the levels as they are now.
    for (Input& in : in_) {
      if (!in.request) continue;
      SOI_RETURN_IF_ERROR(Drain(in));
    }
    const std::int64_t now = clock_.NowNs();
    for (std::size_t i = 0; i < 3; ++i) {
      Input& in = in_[i];
      if (!in.request) continue;
      const int v = gpiod_line_get_value(in.request.get());
      if (v < 0)
        return ErrnoStatus("reading " + std::string(hal::InputLineName(kInputs[i])), errno);
      in.debouncer.Reset(v == 1);
      if (kInputs[i] == InputLine::kEstop) queued_.push_back({InputLine::kEstop, v == 1, now});
    }
    return Status::Ok();
  }

  Status OnDeactivate() override {
    Status first;
    for (std::size_t i = 0; i < 3; ++i) {
      if (!out_[i]) continue;
      const Status s = Set(kOutputs[i], o_.outputs[i].default_value);
      if (first.ok() && !s.ok()) first = s;
    }
    queued_.clear();
    return first;
  }

  Status OnCleanup() override {
    ReleaseAll();
    return Status::Ok();
  }

 private:
  struct Input {
    LineRequest request;
    Debouncer debouncer;
  };

  Status NotWired(const char* kind, std::string_view line) const {
    return FailedPrecondition(name() + ": " + kind + " " + std::string(line) +
                              " is not configured (no gpio." + std::string(line) + " section)");
  }

  Result<gpiod_line*> Find(std::string_view key, const LineOptions& o) {
    gpiod_line* l = nullptr;
    if (o.offset >= 0) {
      if (static_cast<unsigned>(o.offset) < gpiod_chip_num_lines(chip_.get()))
        l = gpiod_chip_get_line(chip_.get(), static_cast<unsigned>(o.offset));
    } else {
      l = gpiod_chip_find_line(chip_.get(), o.name.c_str());
    }
    if (l) return l;
    return NotFound("gpio." + std::string(key) + ": no line " + o.Describe() + " on chip " +
                    Str(gpiod_chip_name(chip_.get())) + " [" + Str(gpiod_chip_label(chip_.get())) +
                    "], " + std::to_string(gpiod_chip_num_lines(chip_.get())) + " " +
                    ListLines(chip_.get()));
  }

  // Two keys naming one line (one by offset, one by name) would fight over it.
  Status CheckUnique(std::string_view key, gpiod_line* l,
                     std::vector<std::pair<std::string, unsigned>>* taken) const {
    const unsigned off = gpiod_line_offset(l);
    for (const auto& [k, o] : *taken) {
      if (o == off) {
        return InvalidArgument("gpio." + std::string(key) + " is line " + std::to_string(off) +
                               ", already gpio." + k);
      }
    }
    taken->emplace_back(std::string(key), off);
    return Status::Ok();
  }

  Status RequestFailed(std::string_view key, const LineOptions& o, gpiod_line* l, int err) const {
    std::string why = ErrnoText(err);
    if (err == EBUSY) why += ", used by '" + Str(gpiod_line_consumer(l)) + "'";
    return Status(err == EBUSY ? StatusCode::kUnavailable : StatusCode::kIoError,
                  "requesting gpio." + std::string(key) + " (line " + o.Describe() + "): " + why);
  }

  Status Set(OutputLine line, bool on) {
    const std::size_t i = static_cast<std::size_t>(line);
    if (!out_[i]) {
      return FailedPrecondition("output " + std::string(hal::OutputLineName(line)) +
                                " is not configured (no gpio." +
                                std::string(hal::OutputLineName(line)) + " section)");
    }
    if (gpiod_line_set_value(out_[i].get(), on ? 1 : 0) != 0)
      return ErrnoStatus("setting " + std::string(hal::OutputLineName(line)), errno);
    return Status::Ok();
  }

  // Reads every queued edge of one line without waiting, feeding them to nothing.
  Status Drain(Input& in) {
    const int fd = gpiod_line_event_get_fd(in.request.get());
    for (;;) {
      pollfd p{fd, POLLIN, 0};
      const int n = ::poll(&p, 1, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return Status::Ok();
      gpiod_line_event ev[16];
      if (gpiod_line_event_read_multiple(in.request.get(), ev, 16) < 0)
        return ErrnoStatus("reading edge events", errno);
    }
  }

  // Polls every input's event fd for up to `timeout_ms` and feeds what came to the debouncers.
  Status WaitAndRead(int timeout_ms) {
    std::array<pollfd, 3> fds{};
    std::array<std::size_t, 3> which{};
    nfds_t n = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      if (!in_[i].request) continue;
      fds[n] = {gpiod_line_event_get_fd(in_[i].request.get()), POLLIN, 0};
      which[n++] = i;
    }
    const int r = ::poll(fds.data(), n, timeout_ms);
    if (r < 0) return errno == EINTR ? Status::Ok() : ErrnoStatus(name() + ": poll", errno);
    for (nfds_t k = 0; k < n; ++k) {
      if (fds[k].revents == 0) continue;
      const std::size_t i = which[k];
      if (fds[k].revents & (POLLERR | POLLHUP | POLLNVAL)) {
        return IoError(name() + ": event fd of " + std::string(hal::InputLineName(kInputs[i])) +
                       " failed");
      }
      gpiod_line_event ev[16];
      const int got = gpiod_line_event_read_multiple(in_[i].request.get(), ev, 16);
      if (got < 0) return ErrnoStatus(name() + ": reading edge events", errno);
      // Kernel stamps are CLOCK_MONOTONIC; carry each edge's age over to the injected clock.
      const std::int64_t mono_now = MonotonicNowNs();
      const std::int64_t clock_now = clock_.NowNs();
      for (int e = 0; e < got; ++e) {
        const std::int64_t t =
            static_cast<std::int64_t>(ev[e].ts.tv_sec) * kNanosPerSecond + ev[e].ts.tv_nsec;
        const std::int64_t age = std::max<std::int64_t>(mono_now - t, 0);
        // Levels are logical already: libgpiod reports edges after applying active-low.
        in_[i].debouncer.OnEdge(ev[e].event_type == GPIOD_LINE_EVENT_RISING_EDGE, clock_now - age);
      }
    }
    return Status::Ok();
  }

  // Queues the changes that became stable by now; returns now.
  std::int64_t SettleDebouncers() {
    const std::int64_t now = clock_.NowNs();
    for (std::size_t i = 0; i < 3; ++i) {
      if (!in_[i].request) continue;
      if (auto c = in_[i].debouncer.Poll(now))
        queued_.push_back({kInputs[i], c->level, c->stamp_ns});
    }
    return now;
  }

  void ReleaseAll() {
    for (Input& in : in_) in.request.Release();
    for (LineRequest& r : out_) r.Release();
    chip_.reset();
  }

  GpiodOptions o_;
  Clock& clock_;
  ChipPtr chip_;
  std::array<Input, 3> in_{};
  std::array<LineRequest, 3> out_{};
  std::deque<hal::GpioEvent> queued_;
};

}  // namespace

bool GpiodAvailable() {
  return true;
}

Result<std::unique_ptr<hal::GpioLines>> CreateGpiodLines(const GpiodOptions& options,
                                                         Clock& clock) {
  SOI_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<hal::GpioLines>(new GpiodLines(options, clock));
}

}  // namespace soi::cart::gpio
