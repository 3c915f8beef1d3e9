// Where a benchmark program writes its pictures: the folder of its --benchmark_out file, or
// the working directory.
#pragma once

#include <filesystem>
#include <string>

namespace soi::bench {

inline std::filesystem::path BenchOutDir(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--benchmark_out=", 0) == 0) {
      const std::filesystem::path p(a.substr(16));
      return p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
    }
  }
  return ".";
}

}  // namespace soi::bench
