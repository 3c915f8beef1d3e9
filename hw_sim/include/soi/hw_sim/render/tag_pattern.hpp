// The printed cell pattern of an AprilTag, built from libapriltag's own family tables (the code
// words and bit positions of tag36h11, tagStandard41h12), so that a real detector decodes the
// rendered tag.
//
// Size convention: a scene's fiducial `size` is the edge of the square whose outline the
// detector finds (the family's width_at_border cells: the outer edge of the black border for
// tag36h11, the outer edge of the inner white ring for tagStandard41h12). The pattern adds the
// white quiet zone around it: one white ring outside the black border (tag36h11's own layout),
// and for the "reversed border" families one white ring outside the outermost data ring.
// Value type; the family tables are read once per call and released (RAII).
#pragma once

#include <cstdint>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::sim {

struct TagPattern {
  int cells = 0;                    // cells across the whole printed pattern, quiet zone included
  int border_cells = 0;             // cells across the detected square (the edge `size` measures)
  std::vector<std::uint8_t> white;  // cells x cells, row-major, row 0 at the top of the tag

  bool IsWhite(int col, int row) const {
    return white[static_cast<std::size_t>(row) * static_cast<std::size_t>(cells) +
                 static_cast<std::size_t>(col)] != 0;
  }
  // Printed edge length for a tag whose detected square has edge `size`.
  double PrintedEdge(double size) const { return size * cells / border_cells; }
  // Whether tag-frame point (x, y) (metres, origin at the centre, x right, y up) is on a white
  // cell; points outside the printed pattern are not on the tag and report white.
  bool WhiteAt(double size, double x, double y) const;
};

// The pattern of tag `id` of `family`; kInvalidArgument naming the id and the family's range.
Result<TagPattern> MakeTagPattern(scene::TagFamily family, int id);

}  // namespace soi::sim
