#include "soi/common/navspace/sphere.hpp"

#include <CGAL/Delaunay_triangulation_on_sphere_2.h>
#include <CGAL/Delaunay_triangulation_on_sphere_traits_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Spatial_sort_traits_adapter_3.h>
#include <CGAL/Triangulation_on_sphere_face_base_2.h>
#include <CGAL/Triangulation_on_sphere_vertex_base_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <mutex>
#include <utility>

#include "space_common.hpp"

namespace soi::nav {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Gt = CGAL::Delaunay_triangulation_on_sphere_traits_2<K>;
using Vb =
    CGAL::Triangulation_vertex_base_with_info_2<SampleId, Gt,
                                                CGAL::Triangulation_on_sphere_vertex_base_2<Gt>>;
using Fb = CGAL::Triangulation_on_sphere_face_base_2<Gt>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using DT = CGAL::Delaunay_triangulation_on_sphere_2<Gt, Tds>;
using Point = K::Point_3;
using VH = DT::Vertex_handle;
using FH = DT::Face_handle;
using geom::Vec3d;

Point ToPoint(const Vec3d& v) {
  return {v.x(), v.y(), v.z()};
}
Vec3d ToVec(const Point& p) {
  return {p.x(), p.y(), p.z()};
}
const Point kCentre(0, 0, 0);

// Sign of det(a, b, q): q's side of the great circle through a and b (exact).
CGAL::Orientation Side(const Point& a, const Point& b, const Point& q) {
  return CGAL::orientation(kCentre, a, b, q);
}

// Nearest point of the great-circle arc a -> b (the shorter one) to direction q, as gnomonic
// weights (x = wa a + wb b up to scale) and the angle from q to it.
struct ArcPoint {
  double wa, wb, angle;
};
ArcPoint NearestOnArc(const Vec3d& q, const Vec3d& a, const Vec3d& b) {
  const Vec3d qn = q.normalized();
  auto angle_to = [&](const Vec3d& x) {
    return std::acos(std::clamp(qn.dot(x.normalized()), -1.0, 1.0));
  };
  const Vec3d n = a.cross(b);
  const double nn = n.squaredNorm();
  ArcPoint at_a{1, 0, angle_to(a)}, at_b{0, 1, angle_to(b)};
  const ArcPoint& end = at_a.angle <= at_b.angle ? at_a : at_b;
  if (!(nn > 0.0)) return end;
  const Vec3d x = qn - (qn.dot(n) / nn) * n;  // projection onto the arc's plane
  if (!(x.squaredNorm() > 0.0) || a.cross(x).dot(n) < 0.0 || x.cross(b).dot(n) < 0.0) return end;
  const double wa = x.cross(b).dot(n) / nn, wb = a.cross(x).dot(n) / nn;
  const double s = wa + wb;
  return {wa / s, wb / s, angle_to(x)};
}

}  // namespace

// Boundary arcs: between solid and ghost faces (samples that leave part of the sphere
// uncovered), or the circle's arcs when every sample lies on one circle (dimension 1).
struct detail::SphereDelaunayImpl : detail::SpaceState<DT, std::pair<VH, VH>> {
  static constexpr const char* kName = "SphereDelaunay";
  static constexpr int kFullDimension = 2;
  using Point = soi::nav::Point;
  using Simplex = FH;
  using Simplices = Tds::Face_range;
  using SortTraits =
      CGAL::Spatial_sort_traits_adapter_3<K, CGAL::Pointer_property_map<Point>::const_type>;

  const std::vector<std::pair<VH, VH>>& Boundary() const {
    std::lock_guard<std::mutex> lock(boundary_mu);
    if (boundary_valid) return boundary;
    boundary.clear();
    if (dt.dimension() == 2) {
      for (auto f = dt.all_faces_begin(); f != dt.all_faces_end(); ++f) {
        if (dt.is_ghost(f)) continue;
        for (int i = 0; i < 3; ++i) {
          if (dt.is_ghost(f->neighbor(i))) {
            boundary.emplace_back(f->vertex(DT::ccw(i)), f->vertex(DT::cw(i)));
          }
        }
      }
    } else if (dt.number_of_vertices() >= 2) {
      std::vector<VH> vs;
      for (auto v = dt.vertices_begin(); v != dt.vertices_end(); ++v) vs.push_back(v);
      if (vs.size() == 2) {
        boundary.emplace_back(vs[0], vs[1]);
      } else {
        // All on one circle: order them by angle around its axis.
        const Vec3d p0 = ToVec(vs[0]->point());
        Vec3d axis = Vec3d::Zero();
        for (std::size_t i = 2; i < vs.size() && !(axis.squaredNorm() > 0.0); ++i) {
          axis = (ToVec(vs[1]->point()) - p0).cross(ToVec(vs[i]->point()) - p0);
        }
        axis.normalize();
        Vec3d centre = Vec3d::Zero();
        for (VH v : vs) centre += ToVec(v->point());
        centre /= static_cast<double>(vs.size());
        const Vec3d u = (p0 - centre).normalized(), w = axis.cross(u);
        std::vector<std::pair<double, VH>> by_angle;
        for (VH v : vs) {
          const Vec3d d = ToVec(v->point()) - centre;
          by_angle.emplace_back(std::atan2(d.dot(w), d.dot(u)), v);
        }
        std::sort(by_angle.begin(), by_angle.end(), [](const auto& x, const auto& y) {
          return x.first != y.first ? x.first < y.first : x.second->info() < y.second->info();
        });
        for (std::size_t i = 0; i < by_angle.size(); ++i) {
          boundary.emplace_back(by_angle[i].second, by_angle[(i + 1) % by_angle.size()].second);
        }
      }
    }
    boundary_valid = true;
    return boundary;
  }

  FH Start() const {
    for (auto f = dt.all_faces_begin(); f != dt.all_faces_end(); ++f) {
      if (!dt.is_ghost(f)) return f;
    }
    return FH();
  }

  // Nearest point on the boundary arcs; exact tests decide whether q lies on an arc.
  Location Clamp(const Point& q, bool degenerate) const {
    Location loc;
    loc.degenerate = degenerate;
    const auto& arcs = Boundary();
    const Vec3d qv = ToVec(q);
    ArcPoint best{1, 0, std::numeric_limits<double>::infinity()};
    std::size_t best_i = 0;
    for (std::size_t i = 0; i < arcs.size(); ++i) {
      const ArcPoint ap =
          NearestOnArc(qv, ToVec(arcs[i].first->point()), ToVec(arcs[i].second->point()));
      if (ap.angle < best.angle) {
        best = ap;
        best_i = i;
      }
    }
    const VH a = arcs[best_i].first, b = arcs[best_i].second;
    auto same_ray = [&](const Point& p) {
      return CGAL::collinear(kCentre, p, q) && ToVec(p).dot(qv) > 0.0;
    };
    const bool at_a = same_ray(a->point()), at_b = same_ray(b->point());
    const bool on_arc =
        at_a || at_b ||
        (degenerate && Side(a->point(), b->point(), q) == CGAL::COPLANAR && best.angle < 1e-9);
    loc.ids[0] = a->info();
    loc.ids[1] = b->info();
    const double raw[2] = {at_a ? 1.0 : best.wa, at_b ? 1.0 : best.wb};
    const bool zero[2] = {at_b || best.wa == 0.0, at_a || best.wb == 0.0};
    detail::FinishWeights(loc, raw, zero, 2);
    if (on_arc) {
      loc.kind = at_a || at_b ? LocateKind::kOnVertex : LocateKind::kOnEdge;
    } else {
      loc.kind = LocateKind::kOutsideHull;
      loc.clamped = true;
      loc.clamp_distance = best.angle;
    }
    return loc;
  }

  Location Locate(const Point& q, FH start, std::uint64_t& rng, FH* last,
                  std::uint64_t* steps) const {
    const std::size_t nv = dt.number_of_vertices();
    if (nv == 0) return Location();
    if (nv == 1) {
      const VH v = dt.vertices_begin();
      const bool same =
          CGAL::collinear(kCentre, v->point(), q) && ToVec(v->point()).dot(ToVec(q)) > 0;
      return detail::OneSampleLocation(
          v->info(), same,
          std::acos(
              std::clamp(ToVec(v->point()).normalized().dot(ToVec(q).normalized()), -1.0, 1.0)));
    }
    if (dt.dimension() < 2) return Clamp(q, true);
    FH f = start;
    CGAL::Orientation o[3];
    // Reaching a ghost face: walked across a boundary arc of the (spherically convex) covered
    // region.
    const bool inside = detail::Walk(
        f, o, rng, last, steps, [&](FH s) { return dt.is_ghost(s); },
        [&](FH s, int i) {
          return Side(s->vertex(DT::ccw(i))->point(), s->vertex(DT::cw(i))->point(), q);
        });
    if (!inside) return Clamp(q, false);
    const Vec3d qv = ToVec(q);
    return detail::SimplexLocation(f, o, [&](int i) {
      // det(edge opposite i, q): barycentric weight of vertex i of the gnomonic projection of q
      // onto the triangle's plane, unnormalised.
      const Vec3d a = ToVec(f->vertex(DT::ccw(i))->point());
      const Vec3d b = ToVec(f->vertex(DT::cw(i))->point());
      return a.cross(b).dot(qv);
    });
  }

  // All hull edges count here, ghost ones included: the whole hull is the spherical Delaunay
  // graph that the nearest-sample search relies on.
  void ForNeighbours(VH v, const std::function<void(VH)>& fn, bool solid_only) const {
    if (dt.number_of_vertices() < 2) return;
    if (dt.dimension() < 2) {
      for (const auto& [a, b] : Boundary()) {
        if (a == v && b != v) fn(b);
        if (b == v && a != v) fn(a);
      }
      return;
    }
    auto fc = dt.incident_faces(v), done = fc;
    do {
      const int i = fc->index(v);
      const FH n = fc->neighbor(DT::cw(i));  // across the edge (v, vertex ccw(i))
      if (!solid_only || !dt.is_ghost(fc) || !dt.is_ghost(n)) fn(fc->vertex(DT::ccw(i)));
    } while (++fc != done);
  }

  // Validates a direction and normalises it.
  static Point Checked(const Vec3d& d, const char* what, std::size_t index) {
    detail::CheckFinite(d.data(), 3, what, index);
    const double n = d.norm();
    if (!(n > 0.0)) {
      throw std::invalid_argument(std::string(what) + ": sample " + std::to_string(index) +
                                  " has a zero direction");
    }
    return ToPoint(d / n);
  }
  static Point Query(const Vec3d& q) { return ToPoint(q); }
  static Point Target(const Vec3d& q) { return ToPoint(q.normalized()); }
  static Vec3d PositionOf(const Point& p) { return ToVec(p); }
  int Dimension() const {
    // CGAL counts -2 (empty), -1 (one vertex), 0 (two), 1 (one circle), 2.
    const int d = dt.dimension();
    return d <= -1 ? d + 1 : (d == 0 ? 1 : d);
  }
  std::vector<Edge> Edges() const {
    std::vector<Edge> out;
    if (dt.dimension() == 2) {
      out = detail::SortedEdges(dt.solid_edges_begin(), dt.solid_edges_end());
    } else if (dt.number_of_vertices() >= 2) {
      for (const auto& [a, b] : Boundary()) {
        out.push_back({std::min(a->info(), b->info()), std::max(a->info(), b->info())});
      }
      std::sort(out.begin(), out.end());
    }
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }

  VH InsertOne(SampleId id, const Point& p, FH hint, std::vector<DuplicateMerge>* merges) {
    const std::size_t before = dt.number_of_vertices();
    const VH v = dt.insert(p, hint);
    if (v == VH()) throw std::invalid_argument("SphereDelaunay::insert: direction is not usable");
    // No new vertex: equal, or closer than CGAL's on-sphere resolution: merged into the existing
    // one.
    return detail::RecordSample(*this, id, v, dt.number_of_vertices() != before, merges);
  }
};

std::vector<Triangle> SphereDelaunay::triangles() const {
  const auto& dt = impl_->dt;
  if (dt.dimension() < 2) return {};
  return detail::Snapshot<Triangle>(dt.solid_faces_begin(), dt.solid_faces_end(),
                                    [&](FH n) { return dt.is_ghost(n); });
}

template class detail::DelaunaySpace<detail::SphereDelaunayImpl, Vec3d, SphereSample>;
template class detail::SpaceLocator<SphereDelaunay, Vec3d>;

}  // namespace soi::nav
