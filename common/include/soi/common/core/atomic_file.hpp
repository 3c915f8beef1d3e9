// Crash-safe whole-file writes (the cart's plans and run progress, a published sea's manifest, a
// batch's plan and task records, a compression's parts): the file is either the old or the new
// content after a power loss, never a torn mix, and never seen half written. Free functions,
// thread-safe for distinct paths.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"

namespace soi {

// Writes `content` to a temporary file next to `path`, fsyncs it, renames it over `path`, and
// fsyncs the directory so the rename itself is durable.
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view content);
// The file's bytes; errors name it (kNotFound when it is missing).
Result<std::string> ReadWholeFile(const std::filesystem::path& path);

}  // namespace soi
