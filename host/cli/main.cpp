// soi: the host suite's command line. Command groups register themselves here; each runs from
// its CLI11 callback and reports failure with an exit code (commands.hpp).
#include <CLI/CLI.hpp>
#include <cstdio>

#include "commands.hpp"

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

}  // namespace soi::cli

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
  soi::cli::RegisterTrackCommands(app);
  soi::cli::RegisterWalkCommands(app);
  soi::cli::RegisterDemoCommands(app);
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
