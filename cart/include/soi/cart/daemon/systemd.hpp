// systemd integration of soi-cartd (Type=notify, WatchdogSec): readiness, the watchdog ping
// and stopping notices through sd_notify, and the journald log sink. Without libsystemd in the
// build (SOI_WITH_SYSTEMD off) or outside systemd (no NOTIFY_SOCKET) every call is a no-op
// and enabled() says so.
// Thread-safety: Ping may be called from any thread; the rest from the main thread.
#pragma once

#include <spdlog/sinks/sink.h>

#include <atomic>
#include <cstdint>
#include <string>

namespace soi::cart::daemon {

class SystemdNotifier {
 public:
  SystemdNotifier();
  bool enabled() const { return enabled_; }
  // WatchdogSec as systemd set it (0: no watchdog); pings should come at half of it.
  std::int64_t watchdog_interval_ns() const { return watchdog_ns_; }

  void Ready(const std::string& status);
  void Status(const std::string& status);
  void Stopping();
  // WATCHDOG=1, at most every half interval (cheap to call every control cycle).
  void Ping(std::int64_t now_ns);

 private:
  bool enabled_ = false;
  std::int64_t watchdog_ns_ = 0;
  std::atomic<std::int64_t> last_ping_ns_{0};
};

// A sink writing to the journal with the syslog priority of each level; null when the build
// has no libsystemd.
spdlog::sink_ptr MakeJournalSink();
// Whether stderr is connected to the journal (systemd sets JOURNAL_STREAM for services).
bool UnderJournal();

}  // namespace soi::cart::daemon
