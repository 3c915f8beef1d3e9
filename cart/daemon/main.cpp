// soi-cartd: the capture cart's daemon (docs/cartd.md).
//
//   soi-cartd --config /etc/soi/cart.yaml            run (under systemd: Type=notify)
//   soi-cartd --config cart.yaml --check-config      validate the config and exit
//
// Exit codes: 0 clean stop (SIGTERM/SIGINT), 2 bad command line or config, 3 a device or the
// API socket could not start, 4 the shutdown reported an error.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "soi/cart/daemon/cartd.hpp"
#include "soi/cart/daemon/config.hpp"
#include "soi/cart/daemon/systemd.hpp"
#include "soi/common/core/log.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitConfig = 2;
constexpr int kExitStart = 3;
constexpr int kExitShutdown = 4;

}  // namespace

// An exception out of main is a bug (the libraries return Status): std::terminate leaves the core
// dump for it, and systemd restarts the daemon.
int main(int argc, char** argv) {  // NOLINT(bugprone-exception-escape)
  using namespace soi::cart::daemon;
  CLI::App app{"soi-cartd: the Sea of Images capture cart daemon"};
  std::string config_path;
  bool check_only = false;
  app.add_option("--config", config_path, "the daemon's YAML config")->required();
  app.add_flag("--check-config", check_only, "validate the config and exit");
  app.set_version_flag("--version", "soi-cartd 0.1.0");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitConfig;
  }

  soi::Result<CartdConfig> config = LoadCartdConfig(config_path);
  if (!config.ok()) {
    std::cerr << "soi-cartd: " << config.status().message() << "\n";
    return kExitConfig;
  }
  if (check_only) {
    std::cout << "soi-cartd: " << config_path << ": ok\n";
    return kExitOk;
  }
  // Under systemd the journal gets structured entries; stderr would duplicate them.
  soi::LogConfig log = config->log;
  const bool journal = UnderJournal();
  if (journal) log.console = false;
  if (soi::Status s = soi::ConfigureLogging(log); !s.ok()) {
    std::cerr << "soi-cartd: " << config_path << ": log: " << s.message() << "\n";
    return kExitConfig;
  }
  if (journal)
    if (auto sink = MakeJournalSink()) soi::AddLogSink(sink);
  auto logger = soi::GetLogger("cartd");

  // Signals are taken synchronously by this thread; every other thread inherits the mask.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  static_cast<void>(signal(SIGPIPE, SIG_IGN));  // SIG_IGN cannot be refused

  soi::Result<std::unique_ptr<Cartd>> daemon = Cartd::Create(std::move(*config));
  if (!daemon.ok()) {
    logger->error("{}", daemon.status().ToString());
    return daemon.status().code() == soi::StatusCode::kInvalidArgument ? kExitConfig : kExitStart;
  }
  if (soi::Status s = (*daemon)->Start(); !s.ok()) {
    logger->error("start: {}", s.ToString());
    (void)(*daemon)->Shutdown();
    return kExitStart;
  }
  std::printf("soi-cartd: ready\n");
  std::fflush(stdout);
  for (;;) {
    int sig = 0;
    if (sigwait(&set, &sig) != 0) continue;
    if (sig == SIGHUP) {
      logger->info("SIGHUP: the config is read at start only; restart to apply changes");
      continue;
    }
    logger->info("{}: stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
    break;
  }
  const soi::Status s = (*daemon)->Shutdown();
  return s.ok() ? kExitOk : kExitShutdown;
}
