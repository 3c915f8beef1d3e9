#include "soi/common/navspace/delaunay3.hpp"

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Spatial_sort_traits_adapter_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <mutex>
#include <utility>

#include "space_common.hpp"

namespace soi::nav {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_3<SampleId, K>;
using Cb = CGAL::Delaunay_triangulation_cell_base_3<K>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
using DT = CGAL::Delaunay_triangulation_3<K, Tds>;
using VH = DT::Vertex_handle;
using CH = DT::Cell_handle;

double Det(const geom::Vec3d& a, const geom::Vec3d& b, const geom::Vec3d& c) {
  return a.dot(b.cross(c));
}

// Boundary simplices: the hull's triangles in dimension 3; the triangles (dimension 2) or
// segments (dimension 1) of a degenerate set. Segments have c == VH().
struct Piece {
  VH a, b, c;
};

}  // namespace

struct detail::Delaunay3Impl : detail::EuclideanState<DT, Piece, geom::Vec3d> {
  static constexpr const char* kName = "Delaunay3";
  using Simplices = Tds::Cell_range;
  using SortTraits =
      CGAL::Spatial_sort_traits_adapter_3<K, CGAL::Pointer_property_map<Point>::const_type>;

  const std::vector<Piece>& Boundary() const {
    std::lock_guard<std::mutex> lock(boundary_mu);
    if (boundary_valid) return boundary;
    boundary.clear();
    const int dim = dt.dimension();
    if (dim == 3) {
      std::vector<CH> cells;
      dt.incident_cells(dt.infinite_vertex(), std::back_inserter(cells));
      for (CH c : cells) {
        const int i = c->index(dt.infinite_vertex());
        // Vertices of the facet opposite i, in the order that faces outwards.
        const int j0 = (i + 1) & 3, j1 = (i + 2) & 3, j2 = (i + 3) & 3;
        boundary.push_back({c->vertex(j0), c->vertex(j1), c->vertex(j2)});
      }
    } else if (dim == 2) {
      for (auto f = dt.finite_facets_begin(); f != dt.finite_facets_end(); ++f) {
        boundary.push_back({f->first->vertex(0), f->first->vertex(1), f->first->vertex(2)});
      }
    } else if (dim == 1) {
      for (auto e = dt.finite_edges_begin(); e != dt.finite_edges_end(); ++e) {
        boundary.push_back({e->first->vertex(e->second), e->first->vertex(e->third), VH()});
      }
    }
    boundary_valid = true;
    return boundary;
  }

  // Nearest point of the boundary pieces. In a degenerate set exact tests decide whether q lies
  // in the lower-dimensional hull (then it is not moved).
  Location Clamp(const Point& q, bool degenerate) const {
    Location loc;
    loc.degenerate = degenerate;
    const auto& pieces = Boundary();
    const geom::Vec3d qv = ToVec(q);
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_i = 0;
    std::array<double, 3> best_w{1, 0, 0};
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      const auto& pc = pieces[i];
      const geom::Vec3d a = ToVec(pc.a->point()), b = ToVec(pc.b->point());
      std::array<double, 3> w{};
      geom::Vec3d p;
      if (pc.c == VH()) {
        const double t = detail::ClosestOnSegment(qv, a, b);
        w = {1.0 - t, t, 0.0};
        p = a + t * (b - a);
      } else {
        const geom::Vec3d c = ToVec(pc.c->point());
        w = detail::ClosestOnTriangle(qv, a, b, c);
        p = w[0] * a + w[1] * b + w[2] * c;
      }
      const double d = (p - qv).norm();
      if (d < best) {
        best = d;
        best_i = i;
        best_w = w;
      }
    }
    const auto& pc = pieces[best_i];
    const int n = pc.c == VH() ? 2 : 3;
    const VH vs[3] = {pc.a, pc.b, pc.c};
    bool zero[3] = {best_w[0] == 0.0, best_w[1] == 0.0, best_w[2] == 0.0};
    bool inside = false;
    if (degenerate) {
      const Point &a = pc.a->point(), &b = pc.b->point();
      if (n == 2) {
        inside = CGAL::collinear(a, b, q) && CGAL::collinear_are_ordered_along_line(a, q, b);
        if (inside) {
          zero[0] = q == b;
          zero[1] = q == a;
        }
      } else {
        const Point& c = pc.c->point();
        if (CGAL::coplanar(a, b, c, q)) {
          const auto o0 = CGAL::coplanar_orientation(b, c, a, q);
          const auto o1 = CGAL::coplanar_orientation(c, a, b, q);
          const auto o2 = CGAL::coplanar_orientation(a, b, c, q);
          inside = o0 != CGAL::NEGATIVE && o1 != CGAL::NEGATIVE && o2 != CGAL::NEGATIVE;
          if (inside) {
            zero[0] = o0 == CGAL::COLLINEAR;
            zero[1] = o1 == CGAL::COLLINEAR;
            zero[2] = o2 == CGAL::COLLINEAR;
          }
        }
      }
    }
    int support = 0;
    for (int i = 0; i < n; ++i) {
      loc.ids[static_cast<std::size_t>(i)] = vs[i]->info();
      support += zero[i] ? 0 : 1;
    }
    detail::FinishWeights(loc, best_w.data(), zero, n);
    if (inside) {
      loc.kind = detail::KindFromSupport(support, 4);
      if (loc.kind == LocateKind::kOnFacet) loc.kind = LocateKind::kInside;  // in a triangle
    } else {
      loc.kind = LocateKind::kOutsideHull;
      loc.clamped = true;
      loc.clamp_distance = best;
    }
    return loc;
  }

  Location Locate(const Point& q, CH start, std::uint64_t& rng, CH* last,
                  std::uint64_t* steps) const {
    const int dim = dt.number_of_vertices() == 0 ? -1 : dt.dimension();
    if (dim < 0) return Location();
    if (dim == 0) return OneSample(q);
    if (dim < 3) return Clamp(q, true);
    CH c = start;
    CGAL::Orientation o[4];
    const bool inside = detail::Walk(
        c, o, rng, last, steps, [&](CH s) { return dt.is_infinite(s); },
        [&](CH s, int i) {
          const Point* p[4] = {&s->vertex(0)->point(), &s->vertex(1)->point(),
                               &s->vertex(2)->point(), &s->vertex(3)->point()};
          p[i] = &q;
          return CGAL::orientation(*p[0], *p[1], *p[2], *p[3]);
        });
    if (!inside) return Clamp(q, false);
    const geom::Vec3d qv = ToVec(q);
    geom::Vec3d v[4];
    for (int i = 0; i < 4; ++i) v[i] = ToVec(c->vertex(i)->point()) - qv;
    return detail::SimplexLocation(c, o, [&](int i) {
      // Volume of the tetrahedron with vertex i replaced by q (relative coordinates keep it
      // accurate): vertex i's barycentric weight, unnormalised.
      geom::Vec3d s[4] = {v[0], v[1], v[2], v[3]};
      s[i] = geom::Vec3d::Zero();
      return Det(s[1] - s[0], s[2] - s[0], s[3] - s[0]);
    });
  }

  void ForNeighbours(VH v, const std::function<void(VH)>& fn, bool /*solid_only*/) const {
    if (dt.dimension() < 1) return;
    std::vector<VH> nb;
    dt.finite_adjacent_vertices(v, std::back_inserter(nb));
    for (VH n : nb) fn(n);
  }
};

std::vector<Tetrahedron> Delaunay3::tetrahedra() const {
  const auto& dt = impl_->dt;
  if (dt.dimension() < 3) return {};
  return detail::Snapshot<Tetrahedron>(dt.finite_cells_begin(), dt.finite_cells_end(),
                                       [&](CH n) { return dt.is_infinite(n); });
}

template class detail::DelaunaySpace<detail::Delaunay3Impl, geom::Vec3d, Sample3>;
template class detail::SpaceLocator<Delaunay3, geom::Vec3d>;

}  // namespace soi::nav
