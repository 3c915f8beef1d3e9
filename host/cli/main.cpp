// soi: the host suite's command line. Command groups register themselves here; each runs from
// its CLI11 callback and reports failure with an exit code (commands.hpp).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "soi/common/config/yaml.hpp"

namespace soi::cli {

void Fail(std::string_view command, int code, const std::string& message) {
  std::fprintf(stderr, "soi %.*s: %s\n", static_cast<int>(command.size()), command.data(),
               message.c_str());
  throw CLI::RuntimeError(code);
}

int ExitCodeFor(const Status& status) {
  switch (status.code()) {
    case StatusCode::kInvalidArgument: return kExitUsage;
    case StatusCode::kFailedPrecondition: return kExitCorrupt;
    default: return kExitCannotOpen;
  }
}

std::pair<std::size_t, std::size_t> ParseIndexRange(std::string_view command,
                                                    const std::string& flag,
                                                    const std::string& spec, std::size_t n) {
  if (spec.empty()) return {0, n};
  const std::size_t colon = spec.find(':');
  if (colon == std::string::npos) {
    Fail(command, kExitUsage, flag + " " + spec + ": expected A:B (indices, B exclusive)");
  }
  auto number = [&](const std::string& s, std::size_t fallback) -> std::size_t {
    if (s.empty()) return fallback;
    std::size_t used = 0;
    unsigned long long v = 0;
    try {
      v = std::stoull(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size())
      Fail(command, kExitUsage, flag + " " + spec + ": \"" + s + "\" is not a number");
    return static_cast<std::size_t>(v);
  };
  const std::size_t a = number(spec.substr(0, colon), 0);
  const std::size_t b = std::min(number(spec.substr(colon + 1), n), n);
  if (a > b) Fail(command, kExitUsage, flag + " " + spec + ": start is after end");
  return {a, b};
}

}  // namespace soi::cli

namespace {

// CLI11 answers --help before it looks at the words, so `soi nonexistent --help` printed the
// top-level help and exited 0. Each command word is checked first: at a level that has
// subcommands and no positional arguments, the next word that is not an option must name one.
// Returns the exit code for a bad word, 0 when every word is known.
int CheckCommandWords(CLI::App& app, int argc, char** argv) {
  CLI::App* level = &app;
  std::string path = "soi";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') return 0;  // options: CLI11's to judge
    const std::vector<CLI::App*> subs = level->get_subcommands([](CLI::App*) { return true; });
    const bool has_positionals =
        !level->get_options([](const CLI::Option* o) { return o->get_positional(); }).empty();
    if (subs.empty() || has_positionals) return 0;
    CLI::App* next = nullptr;
    std::vector<std::string> names;
    for (CLI::App* sub : subs) {
      if (sub->check_name(word)) next = sub;
      names.push_back(sub->get_name());
    }
    if (next == nullptr) {
      const std::vector<std::string_view> candidates(names.begin(), names.end());
      const std::string nearest = soi::config::NearestWord(word, candidates);
      std::string list;
      for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
      std::fprintf(
          stderr, "%s: unknown command '%s'%s\n  commands: %s\n", path.c_str(), word.c_str(),
          nearest.empty() ? "" : (" (did you mean '" + nearest + "'?)").c_str(), list.c_str());
      return soi::cli::kExitUsage;
    }
    level = next;
    path += " " + word;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"soi: Sea of Images host tools (capture datasets, calibration, rendering)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "soi 0.1.0");
  soi::cli::RegisterDatasetCommands(app);
  soi::cli::RegisterCartCommands(app);
  soi::cli::RegisterCalibrationCommands(app);
  soi::cli::RegisterEvalCommands(app);
  soi::cli::RegisterExportCommands(app);
  soi::cli::RegisterErrorModelCommands(app);
  soi::cli::RegisterPlanningCommands(app);
  soi::cli::RegisterRenderCommands(app);
  soi::cli::RegisterFeaturesCommands(app);
  soi::cli::RegisterCloseUpCommands(app);
  soi::cli::RegisterSpacetimeCommands(app);
  soi::cli::RegisterCompressCommands(app);
  soi::cli::RegisterServeCommands(app);
  soi::cli::RegisterTrackCommands(app);
  soi::cli::RegisterBatchCommands(app);
  soi::cli::RegisterWalkCommands(app);
  soi::cli::RegisterDemoCommands(app);
  if (const int rc = CheckCommandWords(app, argc, argv); rc != 0) return rc;
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // the command has printed why
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? soi::cli::kExitOk : soi::cli::kExitUsage;
  }
  return soi::cli::kExitOk;
}
