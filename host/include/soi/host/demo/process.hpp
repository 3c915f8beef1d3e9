// A program run by `soi demo`: the simulator and the cart daemon in the background, and each
// pipeline stage as a `soi` subcommand of its own. Its stdout and stderr go to files in the demo's
// output folder (they are part of what the demo leaves behind), and readiness is a line its
// stdout prints ("soi-sim: ready"), found by reading that file as it grows.
//
// Not thread-safe; one owner. The destructor SIGKILLs and reaps a child still running, so no
// process outlives a demo that failed half-way.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::demo {

class DemoProcess {
 public:
  // Starts `exe args...` (a bare name is looked up on PATH) with stdout to `stdout_path` and stderr
  // to `stderr_path` (truncated; empty: the demo's own stderr, where a stage's progress shows on
  // the terminal). kIoError when the files cannot be opened or the program cannot be started.
  static Result<DemoProcess> Start(const std::filesystem::path& exe,
                                   const std::vector<std::string>& args,
                                   const std::filesystem::path& stdout_path,
                                   const std::filesystem::path& stderr_path);

  DemoProcess(DemoProcess&& other) noexcept;
  DemoProcess& operator=(DemoProcess&& other) noexcept;
  DemoProcess(const DemoProcess&) = delete;
  DemoProcess& operator=(const DemoProcess&) = delete;
  ~DemoProcess();

  // Waits until stdout holds the line `line` (exactly). kTimeout after `timeout`,
  // kUnavailable when the program exits first; both messages end with the tail of its stderr.
  Status WaitForLine(const std::string& line, std::chrono::seconds timeout);
  // Waits for the exit; the exit code (128 + signal when killed by one).
  int Wait();
  // SIGTERM, then SIGKILL after `grace`; the exit code.
  int Stop(std::chrono::seconds grace = std::chrono::seconds(10));
  bool running();

  pid_t pid() const { return pid_; }
  const std::filesystem::path& stdout_path() const { return stdout_path_; }
  const std::filesystem::path& stderr_path() const { return stderr_path_; }
  // The last `lines` lines of its stderr, for error messages.
  std::string StderrTail(int lines = 15) const;

 private:
  DemoProcess() = default;
  pid_t pid_ = -1;
  int exit_code_ = -1;
  std::filesystem::path stdout_path_, stderr_path_;
};

// Runs `exe args...` to its end (stdout and stderr to the files); the exit code, or kIoError.
Result<int> RunToEnd(const std::filesystem::path& exe, const std::vector<std::string>& args,
                     const std::filesystem::path& stdout_path,
                     const std::filesystem::path& stderr_path);

}  // namespace soi::demo
