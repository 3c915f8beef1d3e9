// Plane geometry on the floor (x, y in metres): polygons, segments and sight lines. Used by the
// scene model for validation, the walkable region and fiducial visibility prediction.
//
// Every predicate takes a tolerance `eps` (metres): a point within eps of a segment is on it.
// Scenes are authored in metres within a few hundred metres of the origin, so the default 1e-9
// is far above double rounding and far below anything a scene means. Free functions, no state.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "soi/common/geometry/transform.hpp"

namespace soi::scene {

using geom::Vec2d;
using geom::Vec3d;
using Polygon2 = std::vector<Vec2d>;  // vertices in order, last edge closes back to the first

inline constexpr double kFloorEps = 1e-9;

struct Segment {
  Vec2d a, b;
};

enum class Where { kOutside, kBoundary, kInside };

// Twice the signed area is what the orientation test needs; this is the area itself,
// positive for counter-clockwise vertex order.
double SignedArea(const Polygon2& poly);

// Where p lies relative to a simple polygon (either orientation); the boundary is exact to eps.
Where Locate(const Polygon2& poly, const Vec2d& p, double eps = kFloorEps);

double DistanceToSegment(const Vec2d& p, const Segment& s);
// Distance from p to the nearest edge of the polygon.
double DistanceToBoundary(const Polygon2& poly, const Vec2d& p);

// Whether the polygon is simple and non-degenerate: at least 3 vertices, no repeated vertex, no
// two edges meeting except neighbours at their shared vertex, non-zero area. On failure `why`
// says which vertex or edges are at fault ("edges 0 and 2 cross").
bool IsSimplePolygon(const Polygon2& poly, std::string* why, double eps = kFloorEps);

// Whether the segment a-b is clear of every wall. A sight line is blocked where it crosses a
// wall or passes through a corner with walls on both of its sides. It is not blocked where it
// merely grazes a corner or runs along a wall, nor by a wall that a or b lies on (a fiducial on
// a wall sees past its own wall).
bool SightLineClear(const Vec2d& a, const Vec2d& b, std::span<const Segment> walls,
                    double eps = kFloorEps);

// Convex hull (counter-clockwise, no collinear points) of a point set.
Polygon2 ConvexHull(std::vector<Vec2d> points);

// Triangulation of a simple polygon by ear clipping; indices into `poly`, each triangle
// counter-clockwise. Empty for a polygon that is not simple.
std::vector<std::array<int, 3>> TriangulatePolygon(const Polygon2& poly);

}  // namespace soi::scene
