#include "soi/cart/daemon/systemd.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>

#if SOI_HAVE_SYSTEMD
#include <spdlog/sinks/systemd_sink.h>
#include <systemd/sd-daemon.h>
#endif

namespace soi::cart::daemon {

SystemdNotifier::SystemdNotifier() {
#if SOI_HAVE_SYSTEMD
  enabled_ = std::getenv("NOTIFY_SOCKET") != nullptr;
  std::uint64_t usec = 0;
  if (enabled_ && sd_watchdog_enabled(0, &usec) > 0)
    watchdog_ns_ = static_cast<std::int64_t>(usec) * 1000;
#endif
}

void SystemdNotifier::Ready(const std::string& status) {
#if SOI_HAVE_SYSTEMD
  if (enabled_) sd_notifyf(0, "READY=1\nSTATUS=%s", status.c_str());
#else
  (void)status;
#endif
}

void SystemdNotifier::Status(const std::string& status) {
#if SOI_HAVE_SYSTEMD
  if (enabled_) sd_notifyf(0, "STATUS=%s", status.c_str());
#else
  (void)status;
#endif
}

void SystemdNotifier::Stopping() {
#if SOI_HAVE_SYSTEMD
  if (enabled_) sd_notify(0, "STOPPING=1");
#endif
}

void SystemdNotifier::Ping(std::int64_t now_ns) {
#if SOI_HAVE_SYSTEMD
  if (!enabled_ || watchdog_ns_ <= 0) return;
  const std::int64_t last = last_ping_ns_.load();
  if (now_ns - last < watchdog_ns_ / 2) return;
  std::int64_t expected = last;
  if (last_ping_ns_.compare_exchange_strong(expected, now_ns)) sd_notify(0, "WATCHDOG=1");
#else
  (void)now_ns;
#endif
}

spdlog::sink_ptr MakeJournalSink() {
#if SOI_HAVE_SYSTEMD
  return std::make_shared<spdlog::sinks::systemd_sink_mt>("soi-cartd");
#else
  return nullptr;
#endif
}

bool UnderJournal() {
  const char* js = std::getenv("JOURNAL_STREAM");
  if (js == nullptr) return false;
  // JOURNAL_STREAM is "device:inode" of the stream; it counts only if stderr is that stream.
  unsigned long long dev = 0, ino = 0;
  if (std::sscanf(js, "%llu:%llu", &dev, &ino) != 2) return false;
  struct stat st {};
  if (fstat(2, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev &&
         static_cast<unsigned long long>(st.st_ino) == ino;
}

}  // namespace soi::cart::daemon
