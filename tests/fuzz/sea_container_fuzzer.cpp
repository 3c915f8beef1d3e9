// libFuzzer harness: arbitrary bytes as a sea-of-images container. Parsing must never crash or
// allocate in proportion to a length field it has not checked against the input; whatever
// parses must decode every image or fail with a Status.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "soi/host/sea/sea.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  auto dir = soi::sea::SeaDirectory::ParseFile(bytes, "fuzz.soi");
  if (!dir.ok()) return 0;
  auto dec = soi::sea::SeaDecoder::Create(*dir);
  if (!dec.ok()) return 0;
  // Images this large cannot come from a corpus file; decoding them would only be slow.
  if (static_cast<std::uint64_t>(dir->header().width) * dir->header().height > (1u << 20)) return 0;
  for (std::size_t k = 0; k < dir->nodes().size() && k < 64; ++k) {
    (void)(*dec)->DecodeNode(static_cast<std::int32_t>(k),
                             [&](std::int32_t b) -> soi::Result<std::vector<std::uint8_t>> {
                               const auto& r = dir->blobs()[static_cast<std::size_t>(b)];
                               return std::vector<std::uint8_t>(bytes.begin() + r.offset,
                                                                bytes.begin() + r.offset + r.size);
                             });
  }
  return 0;
}
