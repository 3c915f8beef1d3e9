// Command groups of the `soi` executable. Each group adds its subcommands to the app; a command
// that fails throws CLI::RuntimeError with one of the exit codes below after printing why.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <string_view>
#include <utility>

#include "soi/common/core/status.hpp"

namespace soi::cli {

// Exit codes shared by every command (docs/dataset-format.md lists them for `soi dataset`).
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 2,        // bad command line
  kExitCannotOpen = 3,   // missing path, unreadable or unsupported files, I/O errors
  kExitTornTail = 4,     // `dataset check`: a torn tail was found and not trimmed
  kExitCorrupt = 5,      // `dataset check`/`extract`: corrupt records or frames
  kExitOutputError = 6,  // `dataset extract`: the output could not be written
};

// Prints "soi <command>: <message>" to stderr and ends the command with exit status `code`
// (thrown as CLI::RuntimeError, which main turns into the exit status): how every command fails.
[[noreturn]] void Fail(std::string_view command, int code, const std::string& message);
// The exit code of a controller's failure (host/*/controller.hpp): a bad option is a usage
// error, missing input to work on (no frame with a pose) a corrupt input, anything else an input
// that could not be opened.
int ExitCodeFor(const Status& status);
// "A:B" (either side may be empty; empty: all) as a half-open range of indices within [0, n):
// --frames, --records, --groups. A bad range fails the command naming `flag`.
std::pair<std::size_t, std::size_t> ParseIndexRange(std::string_view command,
                                                    const std::string& flag,
                                                    const std::string& spec, std::size_t n);

// `soi dataset info|check|extract`.
void RegisterDatasetCommands(CLI::App& app);
// `soi cart status|drive|enable|disable|estop|rearm|run|events` (a running soi-cartd).
void RegisterCartCommands(CLI::App& app);
// `soi eval poses` (accuracy against the simulator's truth log).
void RegisterEvalCommands(CLI::App& app);
// `soi calibrate intrinsics` and `soi bundle` (host calibration, docs/calibration.md).
void RegisterCalibrationCommands(CLI::App& app);
// `soi export nerfstudio|colmap` (docs/export.md).
void RegisterExportCommands(CLI::App& app);
// `soi error-model` (docs/error-model.md).
void RegisterErrorModelCommands(CLI::App& app);
// `soi plan-fiducials` (docs/fiducial-planning.md).
void RegisterPlanningCommands(CLI::App& app);
// `soi close-up`: object close-ups for AR (close_up_commands.cpp).
void RegisterCloseUpCommands(CLI::App& app);
// `soi spacetime`: free-viewpoint, free-time video (spacetime_commands.cpp).
void RegisterSpacetimeCommands(CLI::App& app);
// `soi batch track|resume|status|run-task` (host jobs as work units, docs/batch.md).
void RegisterBatchCommands(CLI::App& app);
// `soi track` (offline fiducial detection, docs/tracking-offline.md).
void RegisterTrackCommands(CLI::App& app);
// `soi walk` (the walkthrough viewer, docs/viewer.md).
void RegisterWalkCommands(CLI::App& app);
// `soi demo` (the main job on a simulated scene, README.md).
void RegisterDemoCommands(CLI::App& app);

// `soi compress` and `soi sea info|check` (docs/compression.md).
void RegisterCompressCommands(CLI::App& app);
// `soi sea publish|serve` (docs/serving.md); after RegisterCompressCommands (the `sea` group).
void RegisterServeCommands(CLI::App& app);

// `soi render` (novel views along a path, docs/reconstruction.md).
void RegisterRenderCommands(CLI::App& app);
// `soi features` (feature globalization, docs/features.md).
void RegisterFeaturesCommands(CLI::App& app);

}  // namespace soi::cli
