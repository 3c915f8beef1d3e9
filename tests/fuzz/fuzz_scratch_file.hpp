// For fuzz harnesses whose code under test reads a file: each input is written to one file per
// process (named by `stem` and the process id), removed at exit. Not thread-safe (libFuzzer runs
// one input at a time).
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace soi::fuzz {

// Writes the input to the scratch file and returns its path.
inline const std::filesystem::path& WriteScratchFile(const char* stem, const uint8_t* data,
                                                     size_t size) {
  struct Scratch {
    std::filesystem::path path;
    ~Scratch() {
      std::error_code ec;
      std::filesystem::remove(path, ec);
    }
  };
  static const Scratch scratch{std::filesystem::temp_directory_path() /
                               (std::string(stem) + "_" + std::to_string(::getpid()) + ".soi")};
  std::ofstream out(scratch.path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return scratch.path;
}

}  // namespace soi::fuzz
