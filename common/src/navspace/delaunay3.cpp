#include "soi/common/navspace/delaunay3.hpp"

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Spatial_sort_traits_adapter_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>
#include <CGAL/property_map.h>
#include <CGAL/spatial_sort.h>

#include <mutex>
#include <numeric>
#include <utility>

#include "internal.hpp"

namespace soi::nav {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_3<SampleId, K>;
using Cb = CGAL::Delaunay_triangulation_cell_base_3<K>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
using DT = CGAL::Delaunay_triangulation_3<K, Tds>;
using Point = K::Point_3;
using VH = DT::Vertex_handle;
using CH = DT::Cell_handle;

Point ToPoint(const geom::Vec3d& v) {
  return {v.x(), v.y(), v.z()};
}
geom::Vec3d ToVec(const Point& p) {
  return {p.x(), p.y(), p.z()};
}

double Det(const geom::Vec3d& a, const geom::Vec3d& b, const geom::Vec3d& c) {
  return a.dot(b.cross(c));
}

}  // namespace

struct Delaunay3::Impl {
  DT dt;
  detail::IdRegistry<VH> ids;
  std::uint64_t epoch = 1;
  // Boundary simplices, built on first use after a modification: the hull's triangles in
  // dimension 3; the triangles (dimension 2) or segments (dimension 1) of a degenerate set.
  // Segments have c == VH().
  struct Piece {
    VH a, b, c;
  };
  mutable std::mutex boundary_mu;
  mutable bool boundary_valid = false;
  mutable std::vector<Piece> boundary;

  void modified() {
    ++epoch;
    boundary_valid = false;
  }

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

  CH FixedStart() const {
    const CH c = dt.infinite_vertex()->cell();
    return c->neighbor(c->index(dt.infinite_vertex()));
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
    Location loc;
    const int dim = dt.number_of_vertices() == 0 ? -1 : dt.dimension();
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
    if (dim < 3) return Clamp(q, true);

    CH c = start;
    CH prev;
    CGAL::Orientation o[4];
    std::uint64_t walked = 0;
    for (;;) {
      if (dt.is_infinite(c)) {
        if (last) *last = prev;
        if (steps) *steps += walked;
        return Clamp(q, false);
      }
      ++walked;
      const unsigned r = detail::NextRandom(rng) & 3u;
      bool moved = false;
      const Point* p[4] = {&c->vertex(0)->point(), &c->vertex(1)->point(), &c->vertex(2)->point(),
                           &c->vertex(3)->point()};
      for (unsigned k = 0; k < 4; ++k) {
        const int i = static_cast<int>((r + k) & 3u);
        if (c->neighbor(i) == prev) {
          o[i] = CGAL::POSITIVE;  // we came across this facet from its negative side
          continue;
        }
        const Point* s[4] = {p[0], p[1], p[2], p[3]};
        s[i] = &q;
        o[i] = CGAL::orientation(*s[0], *s[1], *s[2], *s[3]);
        if (o[i] == CGAL::NEGATIVE) {
          prev = c;
          c = c->neighbor(i);
          moved = true;
          break;
        }
      }
      if (!moved) break;
    }
    if (last) *last = c;
    if (steps) *steps += walked;
    double raw[4];
    bool zero[4];
    int support = 0;
    const geom::Vec3d qv = ToVec(q);
    geom::Vec3d v[4];
    for (int i = 0; i < 4; ++i) v[i] = ToVec(c->vertex(i)->point()) - qv;
    for (int i = 0; i < 4; ++i) {
      loc.ids[static_cast<std::size_t>(i)] = c->vertex(i)->info();
      // Volume of the tetrahedron with vertex i replaced by q (relative coordinates keep it
      // accurate): vertex i's barycentric weight, unnormalised.
      geom::Vec3d s[4] = {v[0], v[1], v[2], v[3]};
      s[i] = geom::Vec3d::Zero();
      raw[i] = Det(s[1] - s[0], s[2] - s[0], s[3] - s[0]);
      zero[i] = o[i] == CGAL::COPLANAR;
      support += zero[i] ? 0 : 1;
    }
    detail::FinishWeights(loc, raw, zero, 4);
    loc.kind = detail::KindFromSupport(support, 4);
    return loc;
  }

  void ForNeighbours(VH v, const std::function<void(VH)>& fn) const {
    if (dt.dimension() < 1) return;
    std::vector<VH> nb;
    dt.finite_adjacent_vertices(v, std::back_inserter(nb));
    for (VH n : nb) fn(n);
  }

  VH InsertOne(SampleId id, const Point& p, CH hint, std::vector<DuplicateMerge>* merges) {
    DT::Locate_type lt;
    int li, lj;
    const CH loc = dt.locate(p, lt, li, lj, hint);
    if (lt == DT::VERTEX) {
      const VH v = loc->vertex(li);
      ids.addAlias(id, v->info());
      if (merges) merges->push_back({id, v->info()});
      return v;
    }
    const VH v = dt.insert(p, lt, loc, li, lj);
    v->info() = id;
    ids.addOwner(id, v);
    return v;
  }
};

Delaunay3::Delaunay3() : impl_(std::make_unique<Impl>()) {}
Delaunay3::~Delaunay3() = default;
Delaunay3::Delaunay3(Delaunay3&&) noexcept = default;
Delaunay3& Delaunay3::operator=(Delaunay3&&) noexcept = default;

SampleId Delaunay3::insert(SampleId id, const geom::Vec3d& position) {
  detail::CheckFinite(position.data(), 3, "Delaunay3::insert", 0);
  if (impl_->ids.has(id) || id == kNoSample) {
    throw std::invalid_argument("Delaunay3::insert: sample id " + std::to_string(id) +
                                " is already used (or reserved)");
  }
  impl_->modified();
  return impl_->InsertOne(id, ToPoint(position), CH(), nullptr)->info();
}

std::vector<DuplicateMerge> Delaunay3::insert(std::span<const Sample3> samples) {
  std::unordered_set<SampleId> seen;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    detail::CheckFinite(samples[i].position.data(), 3, "Delaunay3::insert", i);
    if (samples[i].id == kNoSample || impl_->ids.has(samples[i].id) ||
        !seen.insert(samples[i].id).second) {
      throw std::invalid_argument("Delaunay3::insert: sample " + std::to_string(i) + " has id " +
                                  std::to_string(samples[i].id) + ", already used (or reserved)");
    }
  }
  impl_->modified();
  std::vector<Point> pts;
  pts.reserve(samples.size());
  for (const auto& s : samples) pts.push_back(ToPoint(s.position));
  // Exact duplicates inside the batch: the first in input order owns the position.
  std::vector<std::size_t> order(samples.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return CGAL::compare_xyz(pts[a], pts[b]) == CGAL::SMALLER;
  });
  std::vector<std::size_t> unique;
  std::vector<DuplicateMerge> merges;
  for (std::size_t k = 0; k < order.size();) {
    std::size_t e = k + 1;
    while (e < order.size() && pts[order[e]] == pts[order[k]]) ++e;
    unique.push_back(order[k]);
    for (std::size_t j = k + 1; j < e; ++j) merges.push_back({samples[order[j]].id, kNoSample});
    k = e;
  }
  using Pmap = CGAL::Pointer_property_map<Point>::const_type;
  using Traits = CGAL::Spatial_sort_traits_adapter_3<K, Pmap>;
  CGAL::spatial_sort(unique.begin(), unique.end(),
                     Traits(CGAL::make_property_map(std::as_const(pts))));
  CH hint;
  std::unordered_map<std::size_t, SampleId> owner_of_index;
  for (std::size_t idx : unique) {
    const VH v = impl_->InsertOne(samples[idx].id, pts[idx], hint, &merges);
    hint = v->cell();
    owner_of_index[idx] = v->info();
  }
  std::size_t m = 0;
  for (std::size_t k = 0; k < order.size();) {
    std::size_t e = k + 1;
    while (e < order.size() && pts[order[e]] == pts[order[k]]) ++e;
    const SampleId owner = owner_of_index[order[k]];
    for (std::size_t j = k + 1; j < e; ++j, ++m) {
      merges[m].vertex = owner;
      impl_->ids.addAlias(merges[m].alias, owner);
    }
    k = e;
  }
  std::sort(merges.begin(), merges.end(),
            [](const DuplicateMerge& a, const DuplicateMerge& b) { return a.alias < b.alias; });
  return merges;
}

void Delaunay3::remove(SampleId id) {
  const VH v = impl_->ids.vertex(id, "Delaunay3::remove");
  impl_->modified();
  const SampleId heir = impl_->ids.drop(id);
  if (heir == kNoSample) {
    impl_->dt.remove(v);
  } else {
    v->info() = heir;
  }
}

std::vector<SampleId> Delaunay3::collapse(SampleId u, SampleId v) {
  const SampleId ou = impl_->ids.ownerOf(u, "Delaunay3::collapse (u)");
  const SampleId ov = impl_->ids.ownerOf(v, "Delaunay3::collapse (v)");
  const auto nb = neighbours(ou);
  if (ou == ov || !std::binary_search(nb.begin(), nb.end(), ov)) {
    throw std::invalid_argument("Delaunay3::collapse: samples " + std::to_string(u) + " and " +
                                std::to_string(v) + " are not Delaunay neighbours");
  }
  std::vector<SampleId> removed{u};
  if (u != ou) removed.push_back(ou);
  if (const auto* al = impl_->ids.aliasesOf(ou)) {
    for (SampleId a : *al) {
      if (a != u) removed.push_back(a);
    }
  }
  const VH vu = impl_->ids.vertex(ou, "Delaunay3::collapse");
  impl_->modified();
  for (SampleId id : removed) (void)impl_->ids.drop(id);
  impl_->dt.remove(vu);
  return removed;
}

std::size_t Delaunay3::sampleCount() const {
  return impl_->ids.sampleCount();
}
std::size_t Delaunay3::vertexCount() const {
  return impl_->dt.number_of_vertices();
}
bool Delaunay3::contains(SampleId id) const {
  return impl_->ids.has(id);
}
geom::Vec3d Delaunay3::position(SampleId id) const {
  return ToVec(impl_->ids.vertex(id, "Delaunay3::position")->point());
}
SampleId Delaunay3::vertexOf(SampleId id) const {
  return impl_->ids.ownerOf(id, "Delaunay3::vertexOf");
}
std::vector<DuplicateMerge> Delaunay3::duplicates() const {
  return impl_->ids.merges();
}
int Delaunay3::dimension() const {
  return impl_->dt.number_of_vertices() == 0 ? -1 : impl_->dt.dimension();
}

std::vector<SampleId> Delaunay3::neighbours(SampleId id) const {
  const VH v = impl_->ids.vertex(id, "Delaunay3::neighbours");
  std::vector<SampleId> out;
  impl_->ForNeighbours(v, [&](VH n) { out.push_back(n->info()); });
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Edge> Delaunay3::edges() const {
  std::vector<Edge> out;
  const auto& dt = impl_->dt;
  if (dt.dimension() < 1) return out;
  for (auto e = dt.finite_edges_begin(); e != dt.finite_edges_end(); ++e) {
    const SampleId a = e->first->vertex(e->second)->info();
    const SampleId b = e->first->vertex(e->third)->info();
    out.push_back({std::min(a, b), std::max(a, b)});
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Tetrahedron> Delaunay3::tetrahedra() const {
  std::vector<Tetrahedron> out;
  const auto& dt = impl_->dt;
  if (dt.dimension() < 3) return out;
  std::unordered_map<const void*, std::int64_t> index;
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c) {
    index[&*c] = static_cast<std::int64_t>(out.size());
    Tetrahedron t;
    for (int i = 0; i < 4; ++i) t.ids[static_cast<std::size_t>(i)] = c->vertex(i)->info();
    out.push_back(t);
  }
  std::size_t k = 0;
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c, ++k) {
    for (int i = 0; i < 4; ++i) {
      const CH n = c->neighbor(i);
      out[k].neighbours[static_cast<std::size_t>(i)] = dt.is_infinite(n) ? -1 : index.at(&*n);
    }
  }
  return out;
}

Location Delaunay3::locate(const geom::Vec3d& q) const {
  std::uint64_t rng = 0x9E3779B97F4A7C15ull;
  const CH start = impl_->dt.dimension() == 3 ? impl_->FixedStart() : CH();
  return impl_->Locate(ToPoint(q), start, rng, nullptr, nullptr);
}

std::vector<SampleId> Delaunay3::nearest(const geom::Vec3d& q, std::size_t k) const {
  if (impl_->dt.number_of_vertices() == 0) return {};
  const Location loc = locate(q);
  const VH start = impl_->ids.vertex(loc.ids[0], "Delaunay3::nearest");
  const Point p = ToPoint(q);
  return detail::NearestOnGraph(
      start, k, [&](VH v) { return CGAL::squared_distance(v->point(), p); },
      [&](VH v, const auto& fn) { impl_->ForNeighbours(v, fn); }, [](VH v) { return v->info(); });
}

bool Delaunay3::isValid() const {
  return impl_->dt.is_valid();
}

Locator3::Locator3(const Delaunay3& space) : space_(&space) {}

Location Locator3::locate(const geom::Vec3d& q) {
  const auto& impl = *space_->impl_;
  CH start;
  if (impl.dt.dimension() == 3) {
    if (hint_ != nullptr && epoch_ == impl.epoch) {
      start = Tds::Cell_range::s_iterator_to(
          *const_cast<Tds::Cell*>(static_cast<const Tds::Cell*>(hint_)));
    } else {
      start = impl.FixedStart();
    }
  }
  CH last;
  Location loc = impl.Locate(ToPoint(q), start, rng_, &last, &steps_);
  hint_ = last == CH() ? nullptr : &*last;
  epoch_ = impl.epoch;
  return loc;
}

}  // namespace soi::nav
