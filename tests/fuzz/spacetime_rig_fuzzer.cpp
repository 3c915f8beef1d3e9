// Fuzzes rig.json, the crew's account of a multi-video capture (`soi spacetime DIR`): whatever
// ParseRig accepts must keep the format's rules (2..64 uniquely named cameras at finite
// positions, videos resolved to absolute paths, a known layout, rows and columns in range);
// whatever it refuses must say so, naming the file.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <set>
#include <string>

#include "soi/host/spacetime/rig.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = size > 0 ? std::string(reinterpret_cast<const char*>(data), size) : "";
  const soi::Result<soi::spacetime::Rig> rig = soi::spacetime::ParseRig(text, "/capture");
  if (!rig.ok()) {
    if (rig.status().message().find("/capture/rig.json") == std::string::npos) std::abort();
    return 0;
  }
  if (rig->dir != "/capture") std::abort();
  if (rig->layout != "arc" && rig->layout != "row" && rig->layout != "grid") std::abort();
  if (rig->rows < 1 || rig->rows > 64 || rig->columns < 1 || rig->columns > 64) std::abort();
  if (!rig->target.allFinite()) std::abort();
  if (rig->sound_source && !rig->sound_source->allFinite()) std::abort();
  if (rig->cameras.size() < 2 || rig->cameras.size() > 64) std::abort();
  std::set<std::string> names;
  for (const soi::spacetime::RigCameraEntry& c : rig->cameras) {
    if (c.name.empty() || !names.insert(c.name).second) std::abort();
    if (!c.video.is_absolute()) std::abort();
    if (c.row < 0 || c.row > 63 || c.column < 0 || c.column > 63) std::abort();
    if (!c.position.allFinite()) std::abort();
  }
  return 0;
}
