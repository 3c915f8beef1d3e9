// The walkable region as polygons with holes, and the queries motion planning needs on it:
// containment, straight-line clearance, shortest paths (visibility graph over reflex vertices),
// shrinking by a margin (CGAL Boolean operations, exact arithmetic).
//
// WalkableRegion is immutable after construction and safe to query from many threads.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/scene/floor.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::coverage {

using geom::Vec2d;
using scene::Polygon2;

// One connected piece: inside `outer` (counter-clockwise) and outside every hole (clockwise or
// either; orientation is not relied on).
struct RegionPolygon {
  Polygon2 outer;
  std::vector<Polygon2> holes;
};

class WalkableRegion {
 public:
  WalkableRegion() = default;
  explicit WalkableRegion(std::vector<RegionPolygon> polygons);

  const std::vector<RegionPolygon>& polygons() const { return polygons_; }
  bool empty() const { return polygons_.empty(); }
  double Area() const;
  Eigen::AlignedBox2d Bounds() const;

  // Closed region: boundary points are inside. Index of the polygon holding p, or -1.
  int PolygonAt(const Vec2d& p) const;
  bool Contains(const Vec2d& p) const { return PolygonAt(p) >= 0; }
  // Distance from p to the nearest boundary edge (outer or hole).
  double DistanceToBoundary(const Vec2d& p) const;
  // Whether the whole closed segment lies in the closed region (it may run along the boundary
  // or touch a vertex, but not cross to the outside).
  bool SegmentInside(const Vec2d& a, const Vec2d& b) const;
  // The point of the region nearest to p (p itself when inside).
  Vec2d ClosestInside(const Vec2d& p) const;
  // Shortest path from a to b inside the region (both inside): a polyline from a to b. Fails
  // with kNotFound when they lie in different pieces.
  Result<std::vector<Vec2d>> ShortestPath(const Vec2d& a, const Vec2d& b) const;

 private:
  void BuildVisibilityGraph();
  std::vector<RegionPolygon> polygons_;
  std::vector<scene::Segment> edges_;
  std::vector<Vec2d> nodes_;  // reflex vertices: where shortest paths bend
  std::vector<std::vector<std::pair<int, double>>> adjacency_;
};

// The region shrunk by `margin` metres (every boundary edge, outer and holes, pushed inward;
// round corners approximated by circumscribed polygons so the result never exceeds the exact
// offset). Pieces that vanish are dropped; a piece may split in several.
Result<WalkableRegion> ShrinkRegion(const WalkableRegion& region, double margin);

// The part of `region` inside `area` (a simple polygon, either orientation; `what` names it in
// the error when it is not one). May be empty or in several pieces.
Result<WalkableRegion> IntersectRegion(const WalkableRegion& region, const Polygon2& area,
                                       const std::string& what);

// The scene's walkable region as polygons: the explicit outer/holes, or the derived one (the
// union of the rooms minus every wall piece and obstacle footprint grown by the scene's
// margin), then shrunk by `extra_margin`. Matches FloorPlan::IsWalkable up to the polygonal
// approximation of round corners (which only ever removes area).
Result<WalkableRegion> WalkableRegionFromScene(const scene::Scene& scene, double extra_margin);

}  // namespace soi::coverage
