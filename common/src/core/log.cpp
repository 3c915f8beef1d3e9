#include "soi/common/core/log.hpp"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <algorithm>
#include <cctype>
#include <mutex>
#include <vector>

namespace soi {
namespace {

// The one place loggers are kept; spdlog's global registry is not used so that two libraries
// of this project cannot fight over it.
struct LogState {
  std::mutex mu;
  LogConfig config;
  spdlog::level::level_enum level = spdlog::level::info;
  std::map<std::string, spdlog::level::level_enum> module_levels;
  std::vector<spdlog::sink_ptr> config_sinks;  // console / file, from ConfigureLogging
  std::vector<spdlog::sink_ptr> extra_sinks;   // AddLogSink
  std::map<std::string, std::shared_ptr<spdlog::logger>> loggers;
  bool initialised = false;

  void EnsureInitialised() {
    if (initialised) return;
    initialised = true;
    config_sinks.push_back(std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    config_sinks.back()->set_pattern(config.pattern);
  }

  std::vector<spdlog::sink_ptr> AllSinks() const {
    std::vector<spdlog::sink_ptr> all = config_sinks;
    all.insert(all.end(), extra_sinks.begin(), extra_sinks.end());
    return all;
  }

  void Apply(spdlog::logger& logger) const {
    logger.sinks() = AllSinks();
    const auto it = module_levels.find(logger.name());
    logger.set_level(it != module_levels.end() ? it->second : level);
  }

  void ApplyAll() {
    for (auto& [name, logger] : loggers) Apply(*logger);
  }
};

LogState& State() {
  static LogState state;
  return state;
}

}  // namespace

Result<spdlog::level::level_enum> ParseLogLevel(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "warning") lower = "warn";
  static constexpr std::string_view kNames[] = {"trace", "debug",    "info", "warn",
                                                "error", "critical", "off"};
  for (std::size_t i = 0; i < std::size(kNames); ++i) {
    if (lower == kNames[i]) return static_cast<spdlog::level::level_enum>(i);
  }
  return InvalidArgument("unknown log level '" + std::string(name) +
                         "' (expected trace, debug, info, warn, error, critical or off)");
}

Status ConfigureLogging(const LogConfig& config) {
  SOI_ASSIGN_OR_RETURN(const auto level, ParseLogLevel(config.level));
  std::map<std::string, spdlog::level::level_enum> module_levels;
  for (const auto& [module, name] : config.module_levels) {
    auto parsed = ParseLogLevel(name);
    if (!parsed.ok()) return parsed.status().WithContext("module_levels." + module);
    module_levels[module] = *parsed;
  }
  std::vector<spdlog::sink_ptr> sinks;
  if (config.console) sinks.push_back(std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  if (!config.file_path.empty()) {
    try {
      sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(config.file_path));
    } catch (const spdlog::spdlog_ex& e) {
      return IoError("log file '" + config.file_path + "': " + e.what());
    }
  }
  for (auto& sink : sinks) sink->set_pattern(config.pattern);

  LogState& state = State();
  std::lock_guard lock(state.mu);
  state.initialised = true;
  state.config = config;
  state.level = level;
  state.module_levels = std::move(module_levels);
  state.config_sinks = std::move(sinks);
  for (auto& sink : state.extra_sinks) sink->set_pattern(config.pattern);
  state.ApplyAll();
  return Status::Ok();
}

std::shared_ptr<spdlog::logger> GetLogger(const std::string& module) {
  LogState& state = State();
  std::lock_guard lock(state.mu);
  state.EnsureInitialised();
  auto& slot = state.loggers[module];
  if (!slot) {
    slot = std::make_shared<spdlog::logger>(module);
    state.Apply(*slot);
  }
  return slot;
}

void AddLogSink(spdlog::sink_ptr sink) {
  LogState& state = State();
  std::lock_guard lock(state.mu);
  state.EnsureInitialised();
  sink->set_pattern(state.config.pattern);
  state.extra_sinks.push_back(std::move(sink));
  state.ApplyAll();
}

void RemoveLogSink(const spdlog::sink_ptr& sink) {
  LogState& state = State();
  std::lock_guard lock(state.mu);
  std::erase(state.extra_sinks, sink);
  state.ApplyAll();
}

}  // namespace soi
