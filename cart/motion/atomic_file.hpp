// Crash-safe small-file writes for plans and run progress: the file is either the old or the
// new content after a power loss, never a torn mix. Free functions, thread-safe for distinct
// paths.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"

namespace soi::cart::motion {

// Writes `content` to a temporary file next to `path`, fsyncs it, renames it over `path`, and
// fsyncs the directory so the rename itself is durable.
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view content);
Result<std::string> ReadWholeFile(const std::filesystem::path& path);

}  // namespace soi::cart::motion
