// libFuzzer harness: arbitrary bytes as a sea container seen by the prefetcher. Whatever the
// container parser accepts becomes a prefetch tree; the tree check must name any problem, and a
// tree that passes must run the cut (reads, decodes of references and residuals against their
// resident references, evictions under a small budget) without a crash, its invariants intact.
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
#include "soi/host/prefetch/prefetch_source.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/prefetch/sea_tree.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace soi;
  const std::span<const uint8_t> bytes(data, size);
  auto dir = sea::SeaDirectory::ParseFile(bytes, "fuzz.soi");
  if (!dir.ok()) return 0;
  // Images this large cannot come from a corpus file; decoding them would only be slow.
  if (static_cast<std::uint64_t>(dir->header().width) * dir->header().height > (1u << 20)) return 0;
  auto dec = sea::SeaDecoder::Create(*dir);
  if (!dec.ok()) return 0;
  const prefetch::PrefetchTree tree = prefetch::FromSeaDirectory(*dir);
  if (!prefetch::CheckPrefetchTree(tree, size).empty()) return 0;
  const std::filesystem::path& file = fuzz::WriteScratchFile("soi_prefetch_fuzz", data, size);
  ManualClock clock;
  auto reader = prefetch::BandwidthReader::Open(file, {1e6, true}, clock);
  if (!reader.ok()) return 0;
  prefetch::CutOptions o;
  // Room for the root and two more decoded images: swaps and evictions happen.
  o.budget_mb = 3.0 * static_cast<double>(dir->header().width) * dir->header().height * 3 / 1e6;
  auto cut = prefetch::Cut::Create(
      tree, **reader, prefetch::SeaBlobDecoder(*dir, prefetch::SeaImageDecoder(*dir, **dec)), o,
      clock);
  if (!cut.ok()) return 0;
  const auto& root = tree.nodes[static_cast<std::size_t>(tree.root)];
  for (int frame = 0; frame < 8; ++frame) {
    prefetch::ViewerState v;
    v.position = {root.bounds[0] + (root.bounds[2] - root.bounds[0]) * frame / 7.0,
                  root.bounds[1] + (root.bounds[3] - root.bounds[1]) * (7 - frame) / 7.0};
    v.velocity = {1, -1};
    (*cut)->Update(v);
    for (int s = 0; s < 8 && (*cut)->Step(); ++s) {
    }
    (void)(*cut)->Locate(v.position, nullptr);
  }
  if (const std::string e = (*cut)->CheckInvariants(); !e.empty()) {
    std::fprintf(stderr, "cut invariant broken: %s\n", e.c_str());
    std::abort();
  }
  return 0;
}
