// The detections file parser (`soi track`'s output, read by `soi bundle --detections`) on
// arbitrary bytes: an error or a file, never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "soi/host/track/detections_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto r = soi::track::ParseDetectionsFile(text, "fuzz.json");
  if (r.ok()) {
    for (const auto& [frame, dets] : r->by_frame) {
      for (const auto& d : dets)
        if (d.family_id >= r->families.size()) __builtin_trap();
    }
  }
  return 0;
}
