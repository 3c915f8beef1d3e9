// libFuzzer harness: arbitrary bytes as the sea container `soi walk SEA.soi` opens. Whatever the
// container parser accepts, the viewer's reading of its metadata (source.scene_file) names any
// problem, and the viewer's source opens it (with a built-in scene, never one the input names)
// or says why; one that opens renders a few frames from the cut, inside and outside the capture
// hull, without a crash, the cut within its budget.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>

#include "fuzz_scratch_file.hpp"
#include "soi/host/sea/container.hpp"
#include "soi/host/viewer/view_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace soi;
  auto dir = sea::SeaDirectory::ParseFile(std::span<const uint8_t>(data, size), "fuzz.soi");
  if (!dir.ok()) return 0;
  auto scene = sea::SceneFile(*dir, "fuzz.soi");
  if (!scene.ok() && scene.status().message().find("scene_file") == std::string::npos) {
    std::fprintf(stderr, "scene error names no field: %s\n", scene.status().ToString().c_str());
    std::abort();
  }
  // Images this large cannot come from a corpus file; decoding them would only be slow.
  if (static_cast<std::uint64_t>(dir->header().width) * dir->header().height > (1u << 20)) return 0;
  const std::filesystem::path& file = fuzz::WriteScratchFile("soi_viewer_sea_fuzz", data, size);
  viewer::SeaSourceOptions o;
  o.scene = std::filesystem::path(SOI_SCENES_DIR) / "office.yaml";
  o.reader_mb_s = 0;
  o.wait_idle_s = 0.05;
  o.threads = 1;
  // Room for the root and two more decoded images: swaps and evictions happen.
  o.budget_mb = 3.0 * static_cast<double>(dir->header().width) * dir->header().height * 3 / 1e6;
  auto src = viewer::SeaViewSource::Open(file, o);
  if (!src.ok()) return 0;
  const viewer::MapInfo& map = (*src)->map();
  const geom::Vec2d c = map.bounds.center();
  for (const geom::Vec2d& p :
       {c, geom::Vec2d(map.bounds.min()), geom::Vec2d(c + geom::Vec2d(50, -50))}) {
    auto view = (*src)->Render(viewer::ViewerPose{p.x(), p.y(), 30, -20, 60}, 16, 12, {1, -1});
    if (!view.ok()) continue;
    const auto pf = (*src)->Prefetch();
    if (!pf || pf->cached_bytes > pf->budget_bytes) {
      std::fprintf(stderr, "the cut is over its budget\n");
      std::abort();
    }
    if ((*src)->CacheStates().size() != map.capture_points.size()) std::abort();
  }
  return 0;
}
