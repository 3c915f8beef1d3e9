// Motion scripts come from files on soi-sim's command line: any bytes must parse or fail with a
// located error, and a script that parses must answer At() with finite poses inside its hull.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "soi/hw_sim/world/motion_script.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto s = soi::sim::MotionScript::Parse(text, "fuzz.txt");
  if (!s.ok()) {
    if (s.status().message().rfind("fuzz.txt", 0) != 0) std::abort();
    return 0;
  }
  const auto& poses = s->poses();
  if (poses.empty()) std::abort();
  for (std::size_t i = 1; i < poses.size(); ++i)
    if (poses[i].t_ns <= poses[i - 1].t_ns) std::abort();
  for (const std::int64_t t :
       {std::int64_t{-1}, poses.front().t_ns, s->end_ns() / 2 + 1, s->end_ns(), s->end_ns() + 1}) {
    const soi::geom::SE2d p = s->At(t);
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.theta)) std::abort();
  }
  return 0;
}
