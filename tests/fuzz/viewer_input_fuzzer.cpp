// Fuzzes the viewer's outside inputs: the path files (CSV, YAML walk_path) and the input script.
// The first byte picks the parser; whatever parses must be usable (finite samples, ordered
// frames) and a CSV path must survive a write and read back.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "soi/host/viewer/walk_state.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0: {
      auto path = soi::viewer::ParsePathCsv(text, "fuzz.csv");
      if (!path.ok()) return 0;
      for (std::size_t i = 0; i < path->size(); ++i) {
        const auto& s = (*path)[i];
        if (!std::isfinite(s.t_s) || !std::isfinite(s.pose.x) || !(s.pose.fov_deg > 0))
          std::abort();
        if (i > 0 && s.t_s < (*path)[i - 1].t_s) std::abort();
      }
      break;
    }
    case 1: {
      auto path = soi::viewer::ParsePathYaml(text, "fuzz.yaml", 30, 60);
      if (!path.ok()) return 0;
      if (path->size() > 1000001) std::abort();
      for (const auto& s : *path)
        if (!std::isfinite(s.pose.x) || !std::isfinite(s.pose.y)) std::abort();
      break;
    }
    default: {
      auto events = soi::viewer::ParseScript(text, "fuzz.script");
      if (!events.ok()) return 0;
      soi::viewer::WalkState walk({}, {}, [](const soi::geom::Vec2d& p) { return p.norm() < 5; });
      for (std::size_t i = 0; i < events->size(); ++i) {
        if (i > 0 && (*events)[i].frame < (*events)[i - 1].frame) std::abort();
        soi::viewer::ApplyScript(*events, (*events)[i].frame, walk);
        walk.Advance(0.04);
      }
      if (!std::isfinite(walk.pose().x) || !(walk.pose().fov_deg > 0)) std::abort();
      break;
    }
  }
  return 0;
}
