// libFuzzer harness: arbitrary bytes as an index file image. ParseIndex must never crash, hang
// or allocate in proportion to a length field; whatever it accepts must re-encode to the bytes
// it was read from; in a version 2 index the committed end lies within the good part, and no
// good record or issue other than the torn tail lies past the tail's start.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>

#include "soi/common/dataset/record.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  auto scan = soi::dataset::ParseIndex(bytes);
  if (!scan.ok()) return 0;
  uint64_t last_end = soi::dataset::kIndexFileHeaderSize;
  for (const auto& e : scan->entries) {
    std::vector<uint8_t> again;
    if (!soi::dataset::EncodeRecord(e.record, again).ok()) std::abort();
    if (again.size() != e.record_size || e.index_offset < last_end ||
        e.index_offset + e.record_size > size ||
        std::memcmp(again.data(), data + e.index_offset, again.size()) != 0) {
      std::abort();
    }
    last_end = e.index_offset + e.record_size;
  }
  if (scan->torn_tail_offset > size || scan->torn_tail_offset < last_end) std::abort();
  if (scan->index_version >= 2 && (scan->committed_end < soi::dataset::kIndexFileHeaderSize ||
                                   scan->committed_end > scan->torn_tail_offset)) {
    std::abort();
  }
  for (const auto& is : scan->issues) {
    if (is.kind != soi::dataset::IssueKind::kTornTail && is.record_offset >= scan->torn_tail_offset)
      std::abort();
  }
  return 0;
}
