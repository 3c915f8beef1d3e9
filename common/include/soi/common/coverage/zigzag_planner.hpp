// ZigzagPlanner: boustrophedon coverage of the walkable region for automated capture runs. The
// sea of images wants a dense, fairly uniform 2-D sampling of viewpoints, so the cart drives
// straight parallel rows a few centimetres apart, alternating direction.
//
// Method: the region (shrunk by an extra wall margin) is rotated so rows run along x, cut into
// trapezoids at every vertex height, and trapezoids joined one-to-one into boustrophedon cells
// (each cell meets every row line in one interval). Each cell gets its own rows, centred in its
// height (so a corridor thinner than the spacing still gets one row), and is swept bottom-up or
// top-down; cells are visited greedily from the start. Transitions between rows and cells are
// shortest paths inside the region. Turn model: the cart (differential drive) turns in place at
// every row end and path corner, so the plan is made of straight pieces only.
//
// ZigzagPlanner is immutable and thread-safe; plans are plain values.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/coverage/region.hpp"

namespace soi::coverage {

// A part of the region captured denser than the rest (the paper's density where walkthroughs
// go): its own rows, `row_spacing` apart, planned after the whole region's and in the same
// direction, inside the same wall margin.
struct DenseArea {
  std::string name;
  Polygon2 area;  // a simple polygon, metres, in the scene's frame
  double row_spacing = 0.05;
};

struct ZigzagOptions {
  double row_spacing = 0.03;  // metres between rows (2-5 cm for a sea of images)
  double wall_margin = 0.05;  // extra clearance beyond the region's own margin, metres
  // Direction of the rows (radians from +x); unset: the angle with the fewest rows and cells
  // among the longest edge directions and `angle_candidates` evenly spaced angles.
  std::optional<double> row_angle;
  int angle_candidates = 12;
  double speed = 0.18;          // m/s along rows (7 in/s)
  double transit_speed = 0.18;  // m/s on transitions
  double max_accel = 0.25;      // m/s^2, for the duration estimate
  double turn_rate = 0.6;       // rad/s turning in place
  double turn_accel = 1.5;      // rad/s^2
  // Radius around a row that counts as covered (a camera-footprint radius); 0 = spacing / 2.
  double coverage_radius = 0;
  std::vector<DenseArea> dense_areas;

  // Ok, or kInvalidArgument naming the first bad field and its allowed range.
  Status Validate() const;
};

struct ZigzagRow {
  Vec2d start, end;     // driven from start to end
  int cell = 0;         // index into ZigzagPlan::cells
  int dense_area = -1;  // index into options.dense_areas, or -1: a row of the whole region
};

struct ZigzagCell {
  int first_row = 0;  // the cell's rows are rows[first_row, first_row + row_count)
  int row_count = 0;
  double area = 0;  // m^2
};

struct ZigzagStats {
  double input_area = 0;                 // the walkable region given, m^2
  double planned_area = 0;               // after the wall margin: where the cart may drive
  double unreachable_area = 0;           // pieces not connected to the start piece (not planned)
  double covered_fraction = 0;           // of planned_area within coverage_radius of a row
  double covered_fraction_of_input = 0;  // the same, of input_area
  double row_length = 0, transition_length = 0, path_length = 0;  // metres
  double turn_angle = 0;  // total in-place rotation, radians
  double duration_s = 0;  // estimate: trapezoidal speed profiles and turns
  int rows = 0, cells = 0;
  int dense_rows = 0;  // rows of the dense areas (included in `rows`)
};

struct ZigzagPlan {
  ZigzagOptions options;
  double row_angle = 0;  // the direction used
  // Where the cart may drive (the input region shrunk by the wall margin, reachable piece).
  std::vector<RegionPolygon> region;
  std::vector<ZigzagRow> rows;  // in driving order
  // transitions[i] runs from rows[i].end to rows[i + 1].start (both included).
  std::vector<std::vector<Vec2d>> transitions;
  std::vector<ZigzagCell> cells;
  ZigzagStats stats;
};

class ZigzagPlanner {
 public:
  explicit ZigzagPlanner(ZigzagOptions options) : options_(std::move(options)) {}

  // Plans over `region`; `start` (if given) picks the piece to cover and the first cell.
  // Fails on invalid options, an empty region or one that vanishes under the margin.
  Result<ZigzagPlan> Plan(const WalkableRegion& region,
                          std::optional<Vec2d> start = std::nullopt) const;

 private:
  ZigzagOptions options_;
};

// Fraction of `region`'s area within `radius` of some row, sampled on a grid of `resolution`
// metres (0: chosen from the radius and the area).
double CoveredFraction(const WalkableRegion& region, const std::vector<ZigzagRow>& rows,
                       double radius, double resolution = 0);

}  // namespace soi::coverage
