// Child processes for the batch engines: a task's command, and sbatch / squeue / scancel.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::batch::detail {

// Runs argv (argv[0] a path, or a program looked up on PATH) and waits. Its stdout and stderr
// are appended to `log` when given; else stdout goes to `*out` (when not null) and stderr with
// it. Returns the exit status, 128 + N for a child killed by signal N; an error when it could not
// be started.
Result<int> RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log,
                       std::string* out);

// Quoted for sh: 'text' with every ' written as '\''.
std::string ShellQuote(const std::string& text);

}  // namespace soi::batch::detail
