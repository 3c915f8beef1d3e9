// Fuzzes the object capture directory's readers (`soi close-up DIR`): the input, split at its
// first NUL byte, becomes capture.json and rough.obj in a scratch directory. Whatever loads must
// satisfy the format's rules; whatever fails must say why.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "soi/host/vdgm/capture_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  static const fs::path dir =
      fs::temp_directory_path() / ("soi_object_capture_fuzz_" + std::to_string(::getpid()));
  std::error_code ec;
  fs::create_directories(dir, ec);
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = bytes.find('\0');
  std::ofstream(dir / "capture.json", std::ios::binary | std::ios::trunc) << bytes.substr(0, nul);
  std::ofstream(dir / "rough.obj", std::ios::binary | std::ios::trunc)
      << (nul == std::string::npos ? std::string() : bytes.substr(nul + 1));
  auto cap = soi::vdgm::LoadObjectCapture(dir);
  if (!cap.ok()) {
    if (cap.status().message().empty()) std::abort();
    return 0;
  }
  if (cap->views.empty() || cap->rough.faces.empty()) std::abort();
  const int nv = static_cast<int>(cap->rough.vertices.size());
  for (const auto& f : cap->rough.faces)
    for (int i : f)
      if (i < 0 || i >= nv) std::abort();
  for (const auto& v : cap->views)
    if (v.rgb.width() != cap->camera.width || !v.T_world_camera.translation().allFinite())
      std::abort();
  return 0;
}
