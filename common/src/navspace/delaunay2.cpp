#include "soi/common/navspace/delaunay2.hpp"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Spatial_sort_traits_adapter_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <mutex>
#include <utility>

#include "space_common.hpp"

namespace soi::nav {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<SampleId, K>;
using Fb = CGAL::Triangulation_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using DT = CGAL::Delaunay_triangulation_2<K, Tds>;
using Point = K::Point_2;
using VH = DT::Vertex_handle;
using FH = DT::Face_handle;

Point ToPoint(const geom::Vec2d& v) {
  return {v.x(), v.y()};
}
geom::Vec2d ToVec(const Point& p) {
  return {p.x(), p.y()};
}

}  // namespace

// Boundary: the hull edges (dimension 2, counter-clockwise) or the segment chain (dimension 1):
// only clamped and degenerate queries need them.
struct detail::Delaunay2Impl : detail::SpaceState<DT, std::pair<VH, VH>> {
  static constexpr const char* kName = "Delaunay2";
  static constexpr int kFullDimension = 2;
  using Point = soi::nav::Point;
  using Simplex = FH;
  using Simplices = Tds::Face_range;
  using SortTraits =
      CGAL::Spatial_sort_traits_adapter_2<K, CGAL::Pointer_property_map<Point>::const_type>;

  static Point Checked(const geom::Vec2d& v, const char* what, std::size_t index) {
    detail::CheckFinite(v.data(), 2, what, index);
    return ToPoint(v);
  }
  static Point Query(const geom::Vec2d& q) { return ToPoint(q); }
  static Point Target(const geom::Vec2d& q) { return ToPoint(q); }
  static geom::Vec2d PositionOf(const Point& p) { return ToVec(p); }
  int Dimension() const { return dt.number_of_vertices() == 0 ? -1 : dt.dimension(); }
  std::vector<Edge> Edges() const {
    if (dt.dimension() < 1) return {};
    return detail::SortedEdges(dt.finite_edges_begin(), dt.finite_edges_end());
  }

  const std::vector<std::pair<VH, VH>>& Boundary() const {
    std::lock_guard<std::mutex> lock(boundary_mu);
    if (boundary_valid) return boundary;
    boundary.clear();
    if (dt.dimension() == 2) {
      // Each infinite face holds one hull edge, opposite the infinite vertex.
      auto fc = dt.incident_faces(dt.infinite_vertex()), done = fc;
      do {
        const int i = fc->index(dt.infinite_vertex());
        boundary.emplace_back(fc->vertex(DT::ccw(i)), fc->vertex(DT::cw(i)));
      } while (++fc != done);
    } else if (dt.dimension() == 1) {
      // Collinear points: lexicographic order is their order along the line.
      std::vector<VH> chain;
      for (auto v = dt.finite_vertices_begin(); v != dt.finite_vertices_end(); ++v) {
        chain.push_back(v);
      }
      std::sort(chain.begin(), chain.end(), [](VH a, VH b) {
        return CGAL::compare_xy(a->point(), b->point()) == CGAL::SMALLER;
      });
      for (std::size_t i = 0; i + 1 < chain.size(); ++i)
        boundary.emplace_back(chain[i], chain[i + 1]);
    }
    boundary_valid = true;
    return boundary;
  }

  FH Start() const {
    const FH f = dt.infinite_vertex()->face();
    return f->neighbor(f->index(dt.infinite_vertex()));
  }

  // Interpolation on segment [a, b] at parameter t; exact_a / exact_b: q is that endpoint.
  static void SegmentLocation(Location& loc, VH a, VH b, double t, bool exact_a, bool exact_b) {
    loc.ids[0] = a->info();
    loc.ids[1] = b->info();
    const double raw[2] = {1.0 - t, t};
    const bool zero[2] = {exact_b, exact_a};
    detail::FinishWeights(loc, raw, zero, 2);
  }

  // Nearest point of the boundary segments; exact on-segment tests decide whether q moved.
  Location Clamp(const Point& q, bool degenerate) const {
    Location loc;
    loc.degenerate = degenerate;
    const auto& segs = Boundary();
    const geom::Vec2d qv = ToVec(q);
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_i = 0;
    double best_t = 0.0;
    for (std::size_t i = 0; i < segs.size(); ++i) {
      const geom::Vec2d a = ToVec(segs[i].first->point()), b = ToVec(segs[i].second->point());
      const double t = detail::ClosestOnSegment(qv, a, b);
      const double d = (a + t * (b - a) - qv).norm();
      if (d < best) {
        best = d;
        best_i = i;
        best_t = t;
      }
    }
    const VH a = segs[best_i].first, b = segs[best_i].second;
    const bool on_line = CGAL::orientation(a->point(), b->point(), q) == CGAL::COLLINEAR &&
                         CGAL::collinear_are_ordered_along_line(a->point(), q, b->point());
    const bool at_a = q == a->point(), at_b = q == b->point();
    SegmentLocation(loc, a, b, at_a ? 0.0 : (at_b ? 1.0 : best_t), at_a, at_b);
    if (on_line) {
      loc.kind = at_a || at_b ? LocateKind::kOnVertex : LocateKind::kOnEdge;
    } else {
      loc.kind = LocateKind::kOutsideHull;
      loc.clamped = true;
      loc.clamp_distance = best;
    }
    return loc;
  }

  Location Locate(const Point& q, FH start, std::uint64_t& rng, FH* last,
                  std::uint64_t* steps) const {
    Location loc;
    const int dim = dt.dimension();
    if (dim < 0) return loc;
    if (dim == 0) {
      const VH v = dt.finite_vertices_begin();
      loc.degenerate = true;
      loc.size = 1;
      loc.ids[0] = v->info();
      loc.weights[0] = 1.0;
      loc.kind = LocateKind::kOnVertex;
      if (v->point() != q) {
        loc.kind = LocateKind::kOutsideHull;
        loc.clamped = true;
        loc.clamp_distance = (ToVec(v->point()) - ToVec(q)).norm();
      }
      return loc;
    }
    if (dim == 1) return Clamp(q, true);

    FH f = start;
    FH prev;
    CGAL::Orientation o[3];
    std::uint64_t walked = 0;
    for (;;) {
      if (dt.is_infinite(f)) {
        if (last) *last = prev;
        if (steps) *steps += walked;
        return Clamp(q, false);
      }
      ++walked;
      const unsigned r = detail::NextRandom(rng) % 3u;
      bool moved = false;
      for (unsigned k = 0; k < 3; ++k) {
        const int i = static_cast<int>((r + k) % 3u);
        if (f->neighbor(i) == prev) {
          o[i] = CGAL::POSITIVE;  // we came across this edge from its negative side
          continue;
        }
        o[i] = CGAL::orientation(f->vertex(DT::ccw(i))->point(), f->vertex(DT::cw(i))->point(), q);
        if (o[i] == CGAL::NEGATIVE) {
          prev = f;
          f = f->neighbor(i);
          moved = true;
          break;
        }
      }
      if (!moved) break;
    }
    if (last) *last = f;
    if (steps) *steps += walked;
    double raw[3];
    bool zero[3];
    int support = 0;
    for (int i = 0; i < 3; ++i) {
      loc.ids[static_cast<std::size_t>(i)] = f->vertex(i)->info();
      // Twice the area of (q, edge opposite i): the barycentric weight of vertex i, unnormalised.
      const geom::Vec2d a = ToVec(f->vertex(DT::ccw(i))->point()) - ToVec(q);
      const geom::Vec2d b = ToVec(f->vertex(DT::cw(i))->point()) - ToVec(q);
      raw[i] = a.x() * b.y() - a.y() * b.x();
      zero[i] = o[i] == CGAL::COLLINEAR;
      support += zero[i] ? 0 : 1;
    }
    detail::FinishWeights(loc, raw, zero, 3);
    loc.kind = detail::KindFromSupport(support, 3);
    return loc;
  }

  void ForNeighbours(VH v, const std::function<void(VH)>& fn, bool /*solid_only*/) const {
    if (dt.dimension() < 1) return;
    auto vc = dt.incident_vertices(v), done = vc;
    do {
      if (!dt.is_infinite(vc)) fn(vc);
    } while (++vc != done);
  }

  VH InsertOne(SampleId id, const Point& p, FH hint, std::vector<DuplicateMerge>* merges) {
    DT::Locate_type lt;
    int li;
    const FH loc = dt.locate(p, lt, li, hint);
    if (lt == DT::VERTEX) {
      const VH v = loc->vertex(li);
      ids.addAlias(id, v->info());
      if (merges) merges->push_back({id, v->info()});
      return v;
    }
    const VH v = dt.insert(p, lt, loc, li);
    v->info() = id;
    ids.addOwner(id, v);
    return v;
  }
};

std::vector<Triangle> Delaunay2::triangles() const {
  const auto& dt = impl_->dt;
  if (dt.dimension() < 2) return {};
  return detail::Snapshot<Triangle>(dt.finite_faces_begin(), dt.finite_faces_end(),
                                    [&](FH n) { return dt.is_infinite(n); });
}

template class detail::DelaunaySpace<detail::Delaunay2Impl, geom::Vec2d, Sample2>;
template class detail::SpaceLocator<Delaunay2, geom::Vec2d>;

}  // namespace soi::nav
