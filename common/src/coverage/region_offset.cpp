// The CGAL half of the walkable region: Boolean operations in exact arithmetic, so that
// overlapping wall capsules, obstacles touching walls and rooms sharing walls give a clean
// polygon set (no library-free polygon clipper handles those degeneracies reliably).
#include <CGAL/Boolean_set_operations_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_set_2.h>
#include <CGAL/Polygon_with_holes_2.h>

#include <cmath>
#include <numbers>
#include <string>

#include "soi/common/coverage/region.hpp"

namespace soi::coverage {
namespace {

using Kernel = CGAL::Exact_predicates_exact_constructions_kernel;
using Point = Kernel::Point_2;
using CgalPolygon = CGAL::Polygon_2<Kernel>;
using CgalPolygonWithHoles = CGAL::Polygon_with_holes_2<Kernel>;
using PolygonSet = CGAL::Polygon_set_2<Kernel>;

// Sides of the polygon standing in for a circle; circumscribed, so it covers the disc.
constexpr int kCircleSides = 16;

Polygon2 Dedupe(const Polygon2& poly) {
  Polygon2 out;
  for (const Vec2d& p : poly) {
    if (out.empty() || (p - out.back()).norm() > 1e-9) out.push_back(p);
  }
  while (out.size() > 1 && (out.front() - out.back()).norm() <= 1e-9) out.pop_back();
  return out;
}

Result<CgalPolygon> ToCgal(const Polygon2& poly, const std::string& what) {
  const Polygon2 clean = Dedupe(poly);
  std::string why;
  if (!scene::IsSimplePolygon(clean, &why)) {
    return InvalidArgument(what + " is not a simple polygon: " + why);
  }
  CgalPolygon out;
  for (const Vec2d& p : clean) out.push_back(Point(p.x(), p.y()));
  if (out.is_clockwise_oriented()) out.reverse_orientation();
  return out;
}

// Convex hull of the points grown by a circumscribed disc of radius r.
CgalPolygon GrownHull(const std::vector<Vec2d>& points, double r) {
  std::vector<Vec2d> cloud;
  const double R = r / std::cos(std::numbers::pi / kCircleSides);
  for (const Vec2d& c : points) {
    for (int k = 0; k < kCircleSides; ++k) {
      const double a = 2 * std::numbers::pi * (k + 0.5) / kCircleSides;
      cloud.push_back(c + R * Vec2d(std::cos(a), std::sin(a)));
    }
  }
  const Polygon2 hull = scene::ConvexHull(std::move(cloud));
  CgalPolygon out;
  for (const Vec2d& p : hull) out.push_back(Point(p.x(), p.y()));
  return out;
}

Polygon2 FromCgal(const CgalPolygon& poly) {
  Polygon2 out;
  for (auto it = poly.vertices_begin(); it != poly.vertices_end(); ++it) {
    out.emplace_back(CGAL::to_double(it->x()), CGAL::to_double(it->y()));
  }
  return Dedupe(out);
}

WalkableRegion FromSet(const PolygonSet& set) {
  std::vector<CgalPolygonWithHoles> pieces;
  set.polygons_with_holes(std::back_inserter(pieces));
  std::vector<RegionPolygon> out;
  for (const auto& pwh : pieces) {
    if (pwh.is_unbounded()) continue;
    RegionPolygon rp;
    rp.outer = FromCgal(pwh.outer_boundary());
    if (rp.outer.size() < 3 || std::abs(scene::SignedArea(rp.outer)) < 1e-12) continue;
    for (auto h = pwh.holes_begin(); h != pwh.holes_end(); ++h) {
      Polygon2 hole = FromCgal(*h);
      if (hole.size() >= 3) rp.holes.push_back(std::move(hole));
    }
    out.push_back(std::move(rp));
  }
  return WalkableRegion(std::move(out));
}

// Everything within r of any of the segments.
std::vector<CgalPolygon> Capsules(const std::vector<scene::Segment>& segments, double r) {
  std::vector<CgalPolygon> out;
  out.reserve(segments.size());
  for (const auto& s : segments) out.push_back(GrownHull({s.a, s.b}, r));
  return out;
}

std::vector<scene::Segment> EdgesOf(const Polygon2& poly) {
  std::vector<scene::Segment> out;
  for (std::size_t i = 0; i < poly.size(); ++i)
    out.push_back({poly[i], poly[(i + 1) % poly.size()]});
  return out;
}

// The region as a CGAL polygon set; `edges` (if given) gets every boundary edge.
Result<PolygonSet> ToSet(const WalkableRegion& region, std::vector<scene::Segment>* edges) {
  PolygonSet set;
  for (std::size_t i = 0; i < region.polygons().size(); ++i) {
    const RegionPolygon& rp = region.polygons()[i];
    const std::string name = "region polygon " + std::to_string(i);
    SOI_ASSIGN_OR_RETURN(CgalPolygon outer, ToCgal(rp.outer, name + " outer boundary"));
    PolygonSet piece(outer);
    for (std::size_t h = 0; h < rp.holes.size(); ++h) {
      SOI_ASSIGN_OR_RETURN(CgalPolygon hole,
                           ToCgal(rp.holes[h], name + " hole " + std::to_string(h)));
      piece.difference(hole);
      if (edges != nullptr)
        for (const auto& e : EdgesOf(rp.holes[h])) edges->push_back(e);
    }
    if (edges != nullptr)
      for (const auto& e : EdgesOf(rp.outer)) edges->push_back(e);
    set.join(piece);
  }
  return set;
}

}  // namespace

Result<WalkableRegion> ShrinkRegion(const WalkableRegion& region, double margin) {
  if (!(margin >= 0) || !std::isfinite(margin)) {
    return InvalidArgument("shrink margin must be a finite number >= 0 metres, got " +
                           std::to_string(margin));
  }
  std::vector<scene::Segment> edges;
  SOI_ASSIGN_OR_RETURN(PolygonSet set, ToSet(region, &edges));
  if (margin > 0) {
    PolygonSet cut;
    const auto caps = Capsules(edges, margin);
    cut.join(caps.begin(), caps.end());
    set.difference(cut);
  }
  return FromSet(set);
}

Result<WalkableRegion> IntersectRegion(const WalkableRegion& region, const Polygon2& area,
                                       const std::string& what) {
  SOI_ASSIGN_OR_RETURN(PolygonSet set, ToSet(region, nullptr));
  SOI_ASSIGN_OR_RETURN(CgalPolygon clip, ToCgal(area, what));
  set.intersection(clip);
  return FromSet(set);
}

Result<WalkableRegion> WalkableRegionFromScene(const scene::Scene& sc, double extra_margin) {
  if (!(extra_margin >= 0) || !std::isfinite(extra_margin)) {
    return InvalidArgument("extra margin must be a finite number >= 0 metres, got " +
                           std::to_string(extra_margin));
  }
  const scene::Walkable& w = sc.walkable;
  if (w.is_explicit()) {
    RegionPolygon rp{w.outer, w.holes};
    // Validate and normalise through CGAL even with no extra margin (holes may overlap).
    return ShrinkRegion(WalkableRegion({rp}), extra_margin);
  }
  if (sc.rooms.empty()) return InvalidArgument("scene '" + sc.name + "' has no rooms");
  PolygonSet set;
  for (std::size_t i = 0; i < sc.rooms.size(); ++i) {
    SOI_ASSIGN_OR_RETURN(CgalPolygon room,
                         ToCgal(sc.rooms[i].floor, "rooms[" + std::to_string(i) + "].floor"));
    set.join(room);
  }
  const double margin = w.margin + extra_margin;
  const scene::FloorPlan plan(sc);
  std::vector<CgalPolygon> cut;
  if (margin > 0) cut = Capsules(plan.walls(), margin);
  for (const Polygon2& ob : plan.obstacles()) {
    if (margin > 0) {
      cut.push_back(GrownHull(ob, margin));
    } else {
      SOI_ASSIGN_OR_RETURN(CgalPolygon p, ToCgal(ob, "obstacle footprint"));
      cut.push_back(p);
    }
  }
  if (!cut.empty()) {
    PolygonSet cuts;
    cuts.join(cut.begin(), cut.end());
    set.difference(cuts);
  }
  return FromSet(set);
}

}  // namespace soi::coverage
