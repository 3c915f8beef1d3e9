// Fuzzes the path-file parser that `soi render --path` and `soi walk --path` share: the first
// byte picks CSV or YAML. Whatever parses must be usable (finite points, non-decreasing times,
// views in range) and must survive a write and read back.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "soi/host/render/path_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  auto file = data[0] % 2 == 0 ? soi::render::ParsePathCsv(text, "fuzz.csv")
                               : soi::render::ParsePathYaml(text, "fuzz.yaml");
  if (!file.ok()) return 0;
  if (file->points.empty()) std::abort();
  for (std::size_t i = 0; i < file->points.size(); ++i) {
    const auto& p = file->points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) std::abort();
    if (p.fov_deg && !(*p.fov_deg > 0 && *p.fov_deg < 180)) std::abort();
    if (p.pitch_deg && !(std::abs(*p.pitch_deg) < 90)) std::abort();
    if (i > 0 && p.t_s && file->points[i - 1].t_s && *p.t_s < *file->points[i - 1].t_s)
      std::abort();
  }
  if (file->points.size() > 10000) return 0;
  // A timed path must read back the same; the writer fills the views it lacks.
  const auto tmp = std::filesystem::temp_directory_path() /
                   ("render_path_fuzz_" + std::to_string(::getpid()) + ".csv");
  if (!soi::render::WritePathCsv(tmp, file->points).ok()) std::abort();
  auto back = soi::render::ReadPathFile(tmp);
  std::filesystem::remove(tmp);
  if (!back.ok() || back->points.size() != file->points.size()) std::abort();
  for (std::size_t i = 0; i < back->points.size(); ++i) {
    const double scale = std::max(1.0, std::abs(file->points[i].x));
    if (std::abs(back->points[i].x - file->points[i].x) > 1e-7 * scale) std::abort();
  }
  return 0;
}
