#include "soi/common/navspace/delaunay2.hpp"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Spatial_sort_traits_adapter_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/property_map.h>
#include <CGAL/spatial_sort.h>

#include <mutex>
#include <numeric>
#include <utility>

#include "internal.hpp"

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

struct Delaunay2::Impl {
  DT dt;
  detail::IdRegistry<VH> ids;
  std::uint64_t epoch = 1;
  // Hull edges (dimension 2, counter-clockwise) or the segment chain (dimension 1), built on
  // first use after a modification: only clamped and degenerate queries need them.
  mutable std::mutex boundary_mu;
  mutable bool boundary_valid = false;
  mutable std::vector<std::pair<VH, VH>> boundary;

  void modified() {
    ++epoch;
    boundary_valid = false;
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

  FH FixedStart() const {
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

  void ForNeighbours(VH v, const std::function<void(VH)>& fn) const {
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

Delaunay2::Delaunay2() : impl_(std::make_unique<Impl>()) {}
Delaunay2::~Delaunay2() = default;
Delaunay2::Delaunay2(Delaunay2&&) noexcept = default;
Delaunay2& Delaunay2::operator=(Delaunay2&&) noexcept = default;

SampleId Delaunay2::insert(SampleId id, const geom::Vec2d& position) {
  detail::CheckFinite(position.data(), 2, "Delaunay2::insert", 0);
  if (impl_->ids.has(id) || id == kNoSample) {
    throw std::invalid_argument("Delaunay2::insert: sample id " + std::to_string(id) +
                                " is already used (or reserved)");
  }
  impl_->modified();
  return impl_->InsertOne(id, ToPoint(position), FH(), nullptr)->info();
}

std::vector<DuplicateMerge> Delaunay2::insert(std::span<const Sample2> samples) {
  std::unordered_set<SampleId> seen;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    detail::CheckFinite(samples[i].position.data(), 2, "Delaunay2::insert", i);
    if (samples[i].id == kNoSample || impl_->ids.has(samples[i].id) ||
        !seen.insert(samples[i].id).second) {
      throw std::invalid_argument("Delaunay2::insert: sample " + std::to_string(i) + " has id " +
                                  std::to_string(samples[i].id) + ", already used (or reserved)");
    }
  }
  impl_->modified();
  std::vector<Point> pts;
  pts.reserve(samples.size());
  for (const auto& s : samples) pts.push_back(ToPoint(s.position));
  // Exact duplicates inside the batch: the first in input order owns the position, so sort
  // stably and let a later equal point become an alias of it.
  std::vector<std::size_t> order(samples.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return CGAL::compare_xy(pts[a], pts[b]) == CGAL::SMALLER;
  });
  std::vector<DuplicateMerge> merges;
  std::vector<std::size_t> unique;
  for (std::size_t k = 0; k < order.size();) {
    std::size_t e = k + 1;
    while (e < order.size() && pts[order[e]] == pts[order[k]]) ++e;
    unique.push_back(order[k]);
    for (std::size_t j = k + 1; j < e; ++j) {
      merges.push_back({samples[order[j]].id, kNoSample});  // owner filled in below
    }
    k = e;
  }
  using Pmap = CGAL::Pointer_property_map<Point>::const_type;
  using Traits = CGAL::Spatial_sort_traits_adapter_2<K, Pmap>;
  CGAL::spatial_sort(unique.begin(), unique.end(),
                     Traits(CGAL::make_property_map(std::as_const(pts))));
  FH hint;
  std::unordered_map<std::size_t, SampleId> owner_of_index;
  for (std::size_t idx : unique) {
    const VH v = impl_->InsertOne(samples[idx].id, pts[idx], hint, &merges);
    hint = v->face();
    owner_of_index[idx] = v->info();
  }
  // Resolve the in-batch aliases to the owners of their positions.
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

void Delaunay2::remove(SampleId id) {
  const VH v = impl_->ids.vertex(id, "Delaunay2::remove");
  impl_->modified();
  const SampleId heir = impl_->ids.drop(id);
  if (heir == kNoSample) {
    impl_->dt.remove(v);
  } else {
    v->info() = heir;
  }
}

std::vector<SampleId> Delaunay2::collapse(SampleId u, SampleId v) {
  const SampleId ou = impl_->ids.ownerOf(u, "Delaunay2::collapse (u)");
  const SampleId ov = impl_->ids.ownerOf(v, "Delaunay2::collapse (v)");
  const auto nb = neighbours(ou);
  if (ou == ov || !std::binary_search(nb.begin(), nb.end(), ov)) {
    throw std::invalid_argument("Delaunay2::collapse: samples " + std::to_string(u) + " and " +
                                std::to_string(v) + " are not Delaunay neighbours");
  }
  std::vector<SampleId> removed{u};
  if (u != ou) removed.push_back(ou);
  if (const auto* al = impl_->ids.aliasesOf(ou)) {
    for (SampleId a : *al) {
      if (a != u) removed.push_back(a);
    }
  }
  const VH vu = impl_->ids.vertex(ou, "Delaunay2::collapse");
  impl_->modified();
  for (SampleId id : removed) (void)impl_->ids.drop(id);
  impl_->dt.remove(vu);
  return removed;
}

std::size_t Delaunay2::sampleCount() const {
  return impl_->ids.sampleCount();
}
std::size_t Delaunay2::vertexCount() const {
  return impl_->dt.number_of_vertices();
}
bool Delaunay2::contains(SampleId id) const {
  return impl_->ids.has(id);
}
geom::Vec2d Delaunay2::position(SampleId id) const {
  return ToVec(impl_->ids.vertex(id, "Delaunay2::position")->point());
}
SampleId Delaunay2::vertexOf(SampleId id) const {
  return impl_->ids.ownerOf(id, "Delaunay2::vertexOf");
}
std::vector<DuplicateMerge> Delaunay2::duplicates() const {
  return impl_->ids.merges();
}
int Delaunay2::dimension() const {
  return impl_->dt.number_of_vertices() == 0 ? -1 : impl_->dt.dimension();
}

std::vector<SampleId> Delaunay2::neighbours(SampleId id) const {
  const VH v = impl_->ids.vertex(id, "Delaunay2::neighbours");
  std::vector<SampleId> out;
  impl_->ForNeighbours(v, [&](VH n) { out.push_back(n->info()); });
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Edge> Delaunay2::edges() const {
  std::vector<Edge> out;
  const auto& dt = impl_->dt;
  if (dt.dimension() < 1) return out;
  for (auto e = dt.finite_edges_begin(); e != dt.finite_edges_end(); ++e) {
    const SampleId a = e->first->vertex(DT::ccw(e->second))->info();
    const SampleId b = e->first->vertex(DT::cw(e->second))->info();
    out.push_back({std::min(a, b), std::max(a, b)});
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Triangle> Delaunay2::triangles() const {
  std::vector<Triangle> out;
  const auto& dt = impl_->dt;
  if (dt.dimension() < 2) return out;
  std::unordered_map<const void*, std::int64_t> index;
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    index[&*f] = static_cast<std::int64_t>(out.size());
    Triangle t;
    for (int i = 0; i < 3; ++i) t.ids[static_cast<std::size_t>(i)] = f->vertex(i)->info();
    out.push_back(t);
  }
  std::size_t k = 0;
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f, ++k) {
    for (int i = 0; i < 3; ++i) {
      const FH n = f->neighbor(i);
      out[k].neighbours[static_cast<std::size_t>(i)] = dt.is_infinite(n) ? -1 : index.at(&*n);
    }
  }
  return out;
}

Location Delaunay2::locate(const geom::Vec2d& q) const {
  std::uint64_t rng = 0x9E3779B97F4A7C15ull;
  const FH start = impl_->dt.dimension() == 2 ? impl_->FixedStart() : FH();
  return impl_->Locate(ToPoint(q), start, rng, nullptr, nullptr);
}

std::vector<SampleId> Delaunay2::nearest(const geom::Vec2d& q, std::size_t k) const {
  if (impl_->dt.number_of_vertices() == 0) return {};
  const Location loc = locate(q);
  const VH start = impl_->ids.vertex(loc.ids[0], "Delaunay2::nearest");
  const Point p = ToPoint(q);
  return detail::NearestOnGraph(
      start, k, [&](VH v) { return CGAL::squared_distance(v->point(), p); },
      [&](VH v, const auto& fn) { impl_->ForNeighbours(v, fn); }, [](VH v) { return v->info(); });
}

bool Delaunay2::isValid() const {
  return impl_->dt.is_valid();
}

Locator2::Locator2(const Delaunay2& space) : space_(&space) {}

Location Locator2::locate(const geom::Vec2d& q) {
  const auto& impl = *space_->impl_;
  FH start;
  if (impl.dt.dimension() == 2) {
    if (hint_ != nullptr && epoch_ == impl.epoch) {
      start = Tds::Face_range::s_iterator_to(
          *const_cast<Tds::Face*>(static_cast<const Tds::Face*>(hint_)));
    } else {
      start = impl.FixedStart();
    }
  }
  FH last;
  Location loc = impl.Locate(ToPoint(q), start, rng_, &last, &steps_);
  hint_ = last == FH() ? nullptr : &*last;
  epoch_ = impl.epoch;
  return loc;
}

}  // namespace soi::nav
