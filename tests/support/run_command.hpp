// A shell command run to its end for the process tests: its exit status and everything it wrote
// (stdout and stderr together).
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace soi::testing {

struct Ran {
  int rc = -1;
  std::string out;
};

inline Ran RunCommand(const std::string& cmd) {
  const std::filesystem::path log = std::filesystem::temp_directory_path() /
                                    ("soi_test_command_" + std::to_string(::getpid()) + ".log");
  Ran r;
  const int status = std::system((cmd + " > " + log.string() + " 2>&1").c_str());
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  r.out = ss.str();
  std::filesystem::remove(log);
  return r;
}

}  // namespace soi::testing
