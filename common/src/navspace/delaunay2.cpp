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
using VH = DT::Vertex_handle;
using FH = DT::Face_handle;

}  // namespace

// Boundary: the hull edges (dimension 2, counter-clockwise) or the segment chain (dimension 1):
// only clamped and degenerate queries need them.
struct detail::Delaunay2Impl : detail::EuclideanState<DT, std::pair<VH, VH>, geom::Vec2d> {
  static constexpr const char* kName = "Delaunay2";
  using Simplices = Tds::Face_range;
  using SortTraits =
      CGAL::Spatial_sort_traits_adapter_2<K, CGAL::Pointer_property_map<Point>::const_type>;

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
    const int dim = dt.dimension();
    if (dim < 0) return Location();
    if (dim == 0) return OneSample(q);
    if (dim == 1) return Clamp(q, true);
    FH f = start;
    CGAL::Orientation o[3];
    const bool inside = detail::Walk(
        f, o, rng, last, steps, [&](FH s) { return dt.is_infinite(s); },
        [&](FH s, int i) {
          return CGAL::orientation(s->vertex(DT::ccw(i))->point(), s->vertex(DT::cw(i))->point(),
                                   q);
        });
    if (!inside) return Clamp(q, false);
    const geom::Vec2d qv = ToVec(q);
    return detail::SimplexLocation(f, o, [&](int i) {
      // Twice the area of (q, edge opposite i): the barycentric weight of vertex i, unnormalised.
      const geom::Vec2d a = ToVec(f->vertex(DT::ccw(i))->point()) - qv;
      const geom::Vec2d b = ToVec(f->vertex(DT::cw(i))->point()) - qv;
      return a.x() * b.y() - a.y() * b.x();
    });
  }

  void ForNeighbours(VH v, const std::function<void(VH)>& fn, bool /*solid_only*/) const {
    if (dt.dimension() < 1) return;
    auto vc = dt.incident_vertices(v), done = vc;
    do {
      if (!dt.is_infinite(vc)) fn(vc);
    } while (++vc != done);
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
