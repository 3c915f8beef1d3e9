// Fresh temporary paths for tests that create sockets, pty links, files and folders.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace soi::sim::hil {

// A fresh path in the temporary directory: "<tmp>/<stem>-<pid>-<n>".
inline std::string TempPath(const std::string& stem) {
  static int n = 0;
  return (std::filesystem::temp_directory_path() /
          (stem + "-" + std::to_string(getpid()) + "-" + std::to_string(++n)))
      .string();
}

}  // namespace soi::sim::hil
