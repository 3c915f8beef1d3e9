// Logging: spdlog underneath, configured in one place. Each module asks for its own named
// logger (GetLogger("cart.motion")); ConfigureLogging sets level, pattern and sinks for every
// logger, those made before and after the call.
//
// Thread-safety: GetLogger may be called from any thread, and the loggers it returns use
// thread-safe (_mt) sinks. ConfigureLogging, AddLogSink and RemoveLogSink replace the sink list
// of existing loggers, which spdlog does not guard: call them while no other thread is logging
// (start-up, test set-up and tear-down).
#pragma once

#include <spdlog/spdlog.h>

#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"

namespace soi {

struct LogConfig {
  // trace, debug, info, warn, error, critical or off.
  std::string level = "info";
  // Per-module overrides of `level`, by logger name ("cart.motion": "debug").
  std::map<std::string, std::string> module_levels;
  // spdlog pattern; the default gives time, level, module and message.
  std::string pattern = "%Y-%m-%d %H:%M:%S.%e %^%-5l%$ [%n] %v";
  bool console = true;    // log to stderr
  std::string file_path;  // when not empty, also append to this file
};

// Parses a level name (case-insensitive; "warning" is accepted for "warn").
Result<spdlog::level::level_enum> ParseLogLevel(std::string_view name);

// Applies `config` to all loggers. Fails (changing nothing) on an unknown level name or a file
// sink that cannot be opened, naming the field or path.
Status ConfigureLogging(const LogConfig& config);

// The logger of one module, made on first use with the current configuration.
std::shared_ptr<spdlog::logger> GetLogger(const std::string& module);

// Adds a sink to every logger (now and later), e.g. a string sink in a test or the console
// server's live log view; RemoveLogSink takes it away again.
void AddLogSink(spdlog::sink_ptr sink);
void RemoveLogSink(const spdlog::sink_ptr& sink);

}  // namespace soi
