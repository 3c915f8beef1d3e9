// Where a benchmark program writes its files: the folder of its --benchmark_out file, or the
// program's own folder under the build tree (SOI_BENCH_DEFAULT_OUT, set by soi_bench_out in
// tests/CMakeLists.txt), never the working directory. Either is created.
#pragma once

#include <filesystem>
#include <string>
#include <system_error>

#ifndef SOI_BENCH_DEFAULT_OUT
#error "SOI_BENCH_DEFAULT_OUT: declare the program with soi_benchmark or soi_bench_out"
#endif

namespace soi::bench {

inline std::filesystem::path DefaultOutDir() {
  return SOI_BENCH_DEFAULT_OUT;
}

inline std::filesystem::path BenchOutDir(int argc, char** argv) {
  std::filesystem::path dir = DefaultOutDir();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--benchmark_out=", 0) == 0) {
      const std::filesystem::path p(a.substr(16));
      dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  return dir;
}

}  // namespace soi::bench
