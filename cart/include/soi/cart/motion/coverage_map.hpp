// CoverageMap: where images exist on the floor and how dense. A grid over the floor plan's
// bounds counts the frames captured in each cell; cells whose centre is walkable make up the
// area the statistics are taken over. Rendered as a PNG heat map with walls, obstacles and the
// planned rows over it, and as a compact byte grid for the browser console.
//
// Not synchronised: the capture thread adds frames; take a copy (it is a value type) to render
// or serve it from another thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/coverage/region.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"
#include "soi/common/image/image.hpp"

namespace soi::cart::motion {

using geom::Vec2d;
using scene::Polygon2;

struct CoverageMapOptions {
  double cell_size_m = 0.05;
  Status Validate() const;
};

struct CoverageStats {
  std::int64_t frames = 0;          // all frames added
  std::int64_t frames_outside = 0;  // of them, outside the grid (not counted in cells)
  int walkable_cells = 0;
  int covered_cells = 0;        // walkable cells with at least one frame
  double covered_fraction = 0;  // covered_cells / walkable_cells
  double mean_density = 0;      // frames per m^2 over the walkable cells
  double min_density = 0;       // frames per m^2 in the emptiest walkable cell
  double max_density = 0;
};

// What to draw over the heat map.
struct CoverageOverlay {
  std::vector<scene::Segment> walls;
  std::vector<Polygon2> obstacles;
  std::vector<coverage::ZigzagRow> rows;
};

// The grid in a compact form: one byte per cell, row-major from the minimum corner (y up), 255
// for a cell outside the walkable region, else min(count, 254).
struct CompactCoverage {
  int width = 0, height = 0;
  double cell_size_m = 0;
  double origin_x = 0, origin_y = 0;  // world position of cell (0, 0)'s minimum corner
  std::uint32_t max_count = 0;
  std::vector<std::uint8_t> cells;
  // {"format_version":1,"kind":"soi.coverage","width":..,"cells":"<base64>",...}
  std::string ToJson() const;
};

class CoverageMap {
 public:
  // kInvalidArgument for bad options, an empty box or a grid over 16 million cells.
  static Result<CoverageMap> Create(const Eigen::AlignedBox2d& bounds,
                                    const coverage::WalkableRegion& walkable,
                                    const CoverageMapOptions& options = {});

  // Counts a frame captured at (x, y); false (and counted as outside) when off the grid.
  bool AddFrame(double x, double y);
  void Clear();

  int width() const { return width_; }
  int height() const { return height_; }
  double cell_size() const { return cell_; }
  std::uint32_t count(int ix, int iy) const { return counts_[Index(ix, iy)]; }
  bool walkable(int ix, int iy) const { return walkable_[Index(ix, iy)] != 0; }
  CoverageStats Stats() const;

  // Heat map, `pixels_per_cell` pixels a cell, y up; walls white, obstacles grey, rows blue.
  Result<image::Image> Render(const CoverageOverlay& overlay, int pixels_per_cell = 4) const;
  Status WritePng(const std::filesystem::path& path, const CoverageOverlay& overlay,
                  int pixels_per_cell = 4) const;
  CompactCoverage Compact() const;

 private:
  std::size_t Index(int ix, int iy) const {
    return static_cast<std::size_t>(iy) * static_cast<std::size_t>(width_) +
           static_cast<std::size_t>(ix);
  }
  Vec2d origin_{0, 0};
  double cell_ = 0.05;
  int width_ = 0, height_ = 0;
  std::vector<std::uint32_t> counts_;
  std::vector<std::uint8_t> walkable_;
  std::int64_t frames_ = 0, outside_ = 0;
};

}  // namespace soi::cart::motion
