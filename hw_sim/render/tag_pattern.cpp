#include "soi/hw_sim/render/tag_pattern.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>

#include <cmath>
#include <memory>
#include <string>

namespace soi::sim {
namespace {

struct FamilyDeleter {
  scene::TagFamily family;
  void operator()(apriltag_family_t* f) const {
    if (family == scene::TagFamily::kTag36h11) {
      tag36h11_destroy(f);
    } else {
      tagStandard41h12_destroy(f);
    }
  }
};
using FamilyPtr = std::unique_ptr<apriltag_family_t, FamilyDeleter>;

FamilyPtr OpenFamily(scene::TagFamily family) {
  apriltag_family_t* f =
      family == scene::TagFamily::kTag36h11 ? tag36h11_create() : tagStandard41h12_create();
  return FamilyPtr(f, FamilyDeleter{family});
}

}  // namespace

bool TagPattern::WhiteAt(double size, double x, double y) const {
  const double cell = size / border_cells;
  const double half = 0.5 * cells * cell;
  const double col = std::floor((x + half) / cell);
  const double row = std::floor((half - y) / cell);
  if (col < 0 || row < 0 || col >= cells || row >= cells) return true;
  return IsWhite(static_cast<int>(col), static_cast<int>(row));
}

Result<TagPattern> MakeTagPattern(scene::TagFamily family, int id) {
  FamilyPtr fam = OpenFamily(family);
  if (!fam)
    return Internal("libapriltag did not create family " + std::string(TagFamilyName(family)));
  if (id < 0 || static_cast<std::uint32_t>(id) >= fam->ncodes) {
    return InvalidArgument("tag id " + std::to_string(id) + " is outside " + fam->name + " (0.." +
                           std::to_string(fam->ncodes - 1) + ")");
  }
  const int total = fam->total_width;
  const int border = fam->width_at_border;
  // Reversed-border families have data bits out to the edge of total_width: add a white ring.
  const int pad = fam->reversed_border ? 1 : 0;
  TagPattern p;
  p.cells = total + 2 * pad;
  p.border_cells = border;
  p.white.assign(static_cast<std::size_t>(p.cells) * static_cast<std::size_t>(p.cells), 0);
  auto set_white = [&](int col, int row) {
    if (col >= 0 && row >= 0 && col < p.cells && row < p.cells) {
      p.white[static_cast<std::size_t>(row) * static_cast<std::size_t>(p.cells) +
              static_cast<std::size_t>(col)] = 1;
    }
  };
  // The white ring: just outside the black border (normal families), or the outermost ring of
  // the detected square itself (reversed families: a white square on a black ring).
  const int ring_width = fam->reversed_border ? border : border + 2;
  const int ring_start = (total - ring_width) / 2 + pad;
  for (int i = 0; i < ring_width; ++i) {
    set_white(ring_start + i, ring_start);
    set_white(ring_start + i, ring_start + ring_width - 1);
    set_white(ring_start, ring_start + i);
    set_white(ring_start + ring_width - 1, ring_start + i);
  }
  if (pad > 0) {
    for (int i = 0; i < p.cells; ++i) {
      set_white(i, 0);
      set_white(i, p.cells - 1);
      set_white(0, i);
      set_white(p.cells - 1, i);
    }
  }
  // Data bits: bit i of the code word (most significant first) at (bit_x, bit_y) relative to
  // the detected square's top-left cell; a set bit prints white.
  const int border_start = (total - border) / 2 + pad;
  const std::uint64_t code = fam->codes[id];
  for (std::uint32_t i = 0; i < fam->nbits; ++i) {
    if ((code >> (fam->nbits - 1 - i)) & 1u) {
      set_white(static_cast<int>(fam->bit_x[i]) + border_start,
                static_cast<int>(fam->bit_y[i]) + border_start);
    }
  }
  return p;
}

}  // namespace soi::sim
