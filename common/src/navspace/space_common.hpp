// Private: the CGAL-side logic the three navigation spaces share, written once as templates on
// each space's implementation (its triangulation, handles and point type). Only the CGAL
// translation units include this.
//
// An implementation `Impl` (derived from SpaceState; the plane's and spacetime's from
// EuclideanState, which supplies the conversions, Dimension, Edges, Start and InsertOne) provides:
//   kName                      the public class name, for messages
//   kFullDimension             the triangulation dimension in which the walk runs
//   Point, VH, Simplex         CGAL point, vertex handle and face / cell handle
//   Simplices                  the TDS range of Simplex (to turn a locator's hint back into one)
//   SortTraits                 spatial sort traits over a Pointer_property_map<Point>
//   static Point Checked(position, what, index)   validates and converts a position
//   static Point Query(position), Target(position)  a query for locate() / for nearest()
//   static Position PositionOf(point)
//   int Dimension() const, std::vector<Edge> Edges() const
//   VH InsertOne(id, point, hint, merges)
//   Simplex Start() const                          the fixed start of an unhinted walk
//   Location Locate(q, start, rng, last, steps) const
//   void ForNeighbours(v, fn, solid_only) const
#pragma once

#include <CGAL/property_map.h>
#include <CGAL/spatial_sort.h>

#include <array>
#include <cstdint>
#include <mutex>
#include <numeric>
#include <span>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "internal.hpp"
#include "soi/common/navspace/delaunay_space.hpp"

namespace soi::nav::detail {

// What every space keeps next to its triangulation: the ids, the modification epoch (locators
// compare theirs with it) and the boundary pieces, built on first use after a modification.
template <typename DT, typename BoundaryPiece>
struct SpaceState {
  using VH = typename DT::Vertex_handle;

  DT dt;
  IdRegistry<VH> ids;
  std::uint64_t epoch = 1;
  mutable std::mutex boundary_mu;
  mutable bool boundary_valid = false;
  mutable std::vector<BoundaryPiece> boundary;

  void modified() {
    ++epoch;
    boundary_valid = false;
  }
};

// A simplex incident to v (the hint for the next insertion of a spatially sorted batch).
template <typename VH>
auto IncidentSimplex(VH v) {
  if constexpr (requires { v->cell(); }) {
    return v->cell();
  } else {
    return v->face();
  }
}

// State and conversions of the Euclidean spaces (plane, spacetime): positions are Eigen vectors
// of the triangulation's dimension, the hull is bounded by the infinite vertex's simplices, and
// CGAL's locate reports an existing vertex for a duplicate.
template <typename DT, typename BoundaryPiece, typename Position>
struct EuclideanState : SpaceState<DT, BoundaryPiece> {
  using Point = typename DT::Point;
  using VH = typename DT::Vertex_handle;
  using Simplex = decltype(IncidentSimplex(VH()));
  static constexpr int kFullDimension = static_cast<int>(Position::RowsAtCompileTime);

  static Point ToPoint(const Position& v) {
    if constexpr (kFullDimension == 2) {
      return {v.x(), v.y()};
    } else {
      return {v.x(), v.y(), v.z()};
    }
  }
  static Position ToVec(const Point& p) {
    if constexpr (kFullDimension == 2) {
      return {p.x(), p.y()};
    } else {
      return {p.x(), p.y(), p.z()};
    }
  }
  static Point Checked(const Position& v, const char* what, std::size_t index) {
    CheckFinite(v.data(), kFullDimension, what, index);
    return ToPoint(v);
  }
  static Point Query(const Position& q) { return ToPoint(q); }
  static Point Target(const Position& q) { return ToPoint(q); }
  static Position PositionOf(const Point& p) { return ToVec(p); }

  int Dimension() const { return this->dt.number_of_vertices() == 0 ? -1 : this->dt.dimension(); }
  std::vector<Edge> Edges() const;

  // The finite simplex across a hull facet (the fixed start of unhinted walks).
  Simplex Start() const {
    const auto inf = this->dt.infinite_vertex();
    const Simplex s = IncidentSimplex(inf);
    return s->neighbor(s->index(inf));
  }

  // The single sample of a dimension-0 space.
  Location OneSample(const Point& q) const;

  VH InsertOne(SampleId id, const Point& p, Simplex hint, std::vector<DuplicateMerge>* merges) {
    typename DT::Locate_type lt;
    int li = 0, lj = 0;
    Simplex loc;
    if constexpr (kFullDimension == 2) {
      loc = this->dt.locate(p, lt, li, hint);
    } else {
      loc = this->dt.locate(p, lt, li, lj, hint);
    }
    if (lt == DT::VERTEX) return RecordSample(*this, id, loc->vertex(li), false, merges);
    VH v;
    if constexpr (kFullDimension == 2) {
      v = this->dt.insert(p, lt, loc, li);
    } else {
      v = this->dt.insert(p, lt, loc, li, lj);
    }
    return RecordSample(*this, id, v, true, merges);
  }
};

// Records sample `id` on vertex v: a vertex just created is owned by it; an existing one (a
// duplicate position) gets it as an alias, listed in `merges` when given.
template <typename Impl, typename VH>
VH RecordSample(Impl& impl, SampleId id, VH v, bool created, std::vector<DuplicateMerge>* merges) {
  if (!created) {
    impl.ids.addAlias(id, v->info());
    if (merges) merges->push_back({id, v->info()});
    return v;
  }
  v->info() = id;
  impl.ids.addOwner(id, v);
  return v;
}

// Visibility walk over N-simplices from s: at each simplex its facets are tested starting at a
// random one (side(s, i): q's side of the facet opposite vertex i) and the first with q strictly
// behind it is crossed. Returns true with s holding q and o[i] the facets' orientations (POSITIVE
// for the facet it came through), or false once it leaves the hull (outside(s)). *last gets the
// last simplex inside, *steps the simplices visited.
template <int N, typename Simplex, typename Outside, typename Side>
bool Walk(Simplex& s, CGAL::Orientation (&o)[N], std::uint64_t& rng, Simplex* last,
          std::uint64_t* steps, Outside outside, Side side) {
  constexpr unsigned kN = static_cast<unsigned>(N);
  Simplex prev;
  std::uint64_t walked = 0;
  bool inside = true;
  for (;;) {
    if (outside(s)) {
      inside = false;
      break;
    }
    ++walked;
    const unsigned r = NextRandom(rng) % kN;
    bool moved = false;
    for (unsigned k = 0; k < kN; ++k) {
      const int i = static_cast<int>((r + k) % kN);
      if (s->neighbor(i) == prev) {
        o[i] = CGAL::POSITIVE;  // we came across this facet from its negative side
        continue;
      }
      o[i] = side(s, i);
      if (o[i] == CGAL::NEGATIVE) {
        prev = s;
        s = s->neighbor(i);
        moved = true;
        break;
      }
    }
    if (!moved) break;
  }
  if (last) *last = inside ? s : prev;
  if (steps) *steps += walked;
  return inside;
}

// Location in the N-simplex s found by a walk: raw(i) is vertex i's unnormalised weight; the
// facets q lies on (o[i] zero, by the exact predicates) give exactly zero weights.
template <int N, typename Simplex, typename Raw>
Location SimplexLocation(Simplex s, const CGAL::Orientation (&o)[N], Raw raw_of) {
  Location loc;
  double raw[N];
  bool zero[N];
  int support = 0;
  for (int i = 0; i < N; ++i) {
    loc.ids[static_cast<std::size_t>(i)] = s->vertex(i)->info();
    raw[i] = raw_of(i);
    zero[i] = o[i] == CGAL::ZERO;
    support += zero[i] ? 0 : 1;
  }
  FinishWeights(loc, raw, zero, N);
  loc.kind = KindFromSupport(support, N);
  return loc;
}

// A space of one sample: weight 1 on it, clamped (by `distance`) unless the query is on it.
inline Location OneSampleLocation(SampleId id, bool at_it, double distance) {
  Location loc;
  loc.degenerate = true;
  loc.size = 1;
  loc.ids[0] = id;
  loc.weights[0] = 1.0;
  loc.kind = LocateKind::kOnVertex;
  if (!at_it) {
    loc.kind = LocateKind::kOutsideHull;
    loc.clamped = true;
    loc.clamp_distance = distance;
  }
  return loc;
}

template <typename Impl>
std::string What(const char* op) {
  return std::string(Impl::kName) + "::" + op;
}

template <typename Impl, typename P>
SampleId InsertSample(Impl& impl, SampleId id, const P& position) {
  const typename Impl::Point p = Impl::Checked(position, What<Impl>("insert").c_str(), 0);
  if (impl.ids.has(id) || id == kNoSample) {
    throw std::invalid_argument(What<Impl>("insert") + ": sample id " + std::to_string(id) +
                                " is already used (or reserved)");
  }
  impl.modified();
  return impl.InsertOne(id, p, typename Impl::Simplex(), nullptr)->info();
}

// Bulk insertion: validates everything first (nothing is inserted on an error), merges exact
// duplicates inside the batch (the first in input order owns the position: a stable sort lets a
// later equal point become an alias of it), inserts the distinct points in spatial order with
// the previous vertex as the hint, then resolves the in-batch aliases to their owners.
template <typename Impl, typename S>
std::vector<DuplicateMerge> InsertSamples(Impl& impl, std::span<const S> samples) {
  using Point = typename Impl::Point;
  const std::string what = What<Impl>("insert");
  std::vector<Point> pts;
  pts.reserve(samples.size());
  std::unordered_set<SampleId> seen;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    pts.push_back(Impl::Checked(samples[i].position, what.c_str(), i));
    if (samples[i].id == kNoSample || impl.ids.has(samples[i].id) ||
        !seen.insert(samples[i].id).second) {
      throw std::invalid_argument(what + ": sample " + std::to_string(i) + " has id " +
                                  std::to_string(samples[i].id) + ", already used (or reserved)");
    }
  }
  impl.modified();
  std::vector<std::size_t> order(samples.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return CGAL::compare_lexicographically(pts[a], pts[b]) == CGAL::SMALLER;
  });
  // Calls fn(first, end) for each run [first, end) of equal points in `order`.
  auto for_runs = [&](auto&& fn) {
    for (std::size_t k = 0; k < order.size();) {
      std::size_t e = k + 1;
      while (e < order.size() && pts[order[e]] == pts[order[k]]) ++e;
      fn(k, e);
      k = e;
    }
  };
  std::vector<DuplicateMerge> merges;
  std::vector<std::size_t> unique;
  for_runs([&](std::size_t k, std::size_t e) {
    unique.push_back(order[k]);
    for (std::size_t j = k + 1; j < e; ++j) {
      merges.push_back({samples[order[j]].id, kNoSample});  // owner filled in below
    }
  });
  using SortTraits = typename Impl::SortTraits;
  CGAL::spatial_sort(unique.begin(), unique.end(),
                     SortTraits(CGAL::make_property_map(std::as_const(pts))));
  typename Impl::Simplex hint;
  std::unordered_map<std::size_t, SampleId> owner_of_index;
  for (std::size_t idx : unique) {
    const auto v = impl.InsertOne(samples[idx].id, pts[idx], hint, &merges);
    hint = IncidentSimplex(v);
    owner_of_index[idx] = v->info();
  }
  std::size_t m = 0;
  for_runs([&](std::size_t k, std::size_t e) {
    const SampleId owner = owner_of_index[order[k]];
    for (std::size_t j = k + 1; j < e; ++j, ++m) {
      merges[m].vertex = owner;
      impl.ids.addAlias(merges[m].alias, owner);
    }
  });
  // Positions the space merges without their being equal (directions on the sphere closer than
  // its resolution) met in spatial order, so the vertex went to whichever came first there. As
  // for exact duplicates, the first in input order owns it and the others follow in input order,
  // whatever the sort did (which differs with the last bits of the normalised directions).
  std::unordered_map<SampleId, std::size_t> input_index;
  input_index.reserve(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) input_index.emplace(samples[i].id, i);
  std::unordered_set<SampleId> near_owners;
  for (std::size_t j = m; j < merges.size(); ++j) {
    if (input_index.count(merges[j].vertex) != 0) near_owners.insert(merges[j].vertex);
  }
  for (const SampleId owner : near_owners) {
    // A vertex created by this call: its owner and aliases are all from this call.
    std::vector<SampleId> group{owner};
    if (const auto* aliases = impl.ids.aliasesOf(owner)) {
      group.insert(group.end(), aliases->begin(), aliases->end());
    }
    std::sort(group.begin(), group.end(),
              [&](SampleId a, SampleId b) { return input_index.at(a) < input_index.at(b); });
    const auto v = impl.ids.vertex(owner, Impl::kName, "insert");
    impl.ids.regroup(group);
    v->info() = group.front();
  }
  if (!near_owners.empty()) {
    merges.clear();
    for (const auto& s : samples) {
      if (!impl.ids.isOwner(s.id)) {
        merges.push_back({s.id, impl.ids.ownerOf(s.id, Impl::kName, "insert")});
      }
    }
  }
  std::sort(merges.begin(), merges.end(),
            [](const DuplicateMerge& a, const DuplicateMerge& b) { return a.alias < b.alias; });
  return merges;
}

// Removes one sample; the earliest alias (if any) inherits its vertex.
template <typename Impl>
void RemoveSample(Impl& impl, SampleId id) {
  const auto v = impl.ids.vertex(id, Impl::kName, "remove");
  impl.modified();
  const SampleId heir = impl.ids.drop(id);
  if (heir == kNoSample) {
    impl.dt.remove(v);
  } else {
    v->info() = heir;
  }
}

// Delaunay neighbours (the solid ones on the sphere) of a sample's vertex, sorted.
template <typename Impl>
std::vector<SampleId> SortedNeighbours(const Impl& impl, SampleId id) {
  const auto v = impl.ids.vertex(id, Impl::kName, "neighbours");
  std::vector<SampleId> out;
  impl.ForNeighbours(
      v, [&](typename Impl::VH n) { out.push_back(n->info()); }, true);
  std::sort(out.begin(), out.end());
  return out;
}

// Half-edge collapse u -> v: u's vertex goes with every sample on it (u first).
template <typename Impl>
std::vector<SampleId> CollapseSamples(Impl& impl, SampleId u, SampleId v) {
  const SampleId ou = impl.ids.ownerOf(u, Impl::kName, "collapse (u)");
  const SampleId ov = impl.ids.ownerOf(v, Impl::kName, "collapse (v)");
  const auto nb = SortedNeighbours(impl, ou);
  if (ou == ov || !std::binary_search(nb.begin(), nb.end(), ov)) {
    throw std::invalid_argument(What<Impl>("collapse") + ": samples " + std::to_string(u) +
                                " and " + std::to_string(v) + " are not Delaunay neighbours");
  }
  std::vector<SampleId> removed{u};
  if (u != ou) removed.push_back(ou);
  if (const auto* al = impl.ids.aliasesOf(ou)) {
    for (SampleId a : *al) {
      if (a != u) removed.push_back(a);
    }
  }
  const auto vu = impl.ids.vertex(ou, Impl::kName, "collapse");
  impl.modified();
  for (SampleId id : removed) (void)impl.ids.drop(id);
  impl.dt.remove(vu);
  return removed;
}

// The two sample ids of a CGAL edge (a (face, i) pair in 2-D, a (cell, i, j) triple in 3-D).
template <typename E>
Edge EdgeOf(const E& e) {
  SampleId a = kNoSample;
  SampleId b = kNoSample;
  if constexpr (requires { e.third; }) {
    a = e.first->vertex(e.second)->info();
    b = e.first->vertex(e.third)->info();
  } else {
    a = e.first->vertex((e.second + 1) % 3)->info();  // ccw(i)
    b = e.first->vertex((e.second + 2) % 3)->info();  // cw(i)
  }
  return {std::min(a, b), std::max(a, b)};
}

template <typename It>
std::vector<Edge> SortedEdges(It begin, It end) {
  std::vector<Edge> out;
  for (It e = begin; e != end; ++e) out.push_back(EdgeOf(*e));
  std::sort(out.begin(), out.end());
  return out;
}

// Snapshot of the simplices in [begin, end) with the index of the neighbour across each facet
// (-1 where `outside(neighbour)`, i.e. at the hull boundary).
template <typename Out, typename It, typename Outside>
std::vector<Out> Snapshot(It begin, It end, Outside outside) {
  constexpr int kN = static_cast<int>(std::tuple_size_v<decltype(Out::ids)>);
  std::vector<Out> out;
  std::unordered_map<const void*, std::int64_t> index;
  for (It s = begin; s != end; ++s) {
    index[&*s] = static_cast<std::int64_t>(out.size());
    Out t;
    for (int i = 0; i < kN; ++i) t.ids[static_cast<std::size_t>(i)] = s->vertex(i)->info();
    out.push_back(t);
  }
  std::size_t k = 0;
  for (It s = begin; s != end; ++s, ++k) {
    for (int i = 0; i < kN; ++i) {
      const auto nb = s->neighbor(i);
      out[k].neighbours[static_cast<std::size_t>(i)] = outside(nb) ? -1 : index.at(&*nb);
    }
  }
  return out;
}

template <typename Impl>
Location LocateUnhinted(const Impl& impl, const typename Impl::Point& q) {
  std::uint64_t rng = 0x9E3779B97F4A7C15ull;
  using Simplex = typename Impl::Simplex;
  const Simplex start = impl.dt.dimension() == Impl::kFullDimension ? impl.Start() : Simplex();
  return impl.Locate(q, start, rng, nullptr, nullptr);
}

// A locator's walk: from its last simplex while the space is unmodified, else from the fixed
// start.
template <typename Impl>
Location LocateHinted(const Impl& impl, const typename Impl::Point& q, const void*& hint,
                      std::uint64_t& epoch, std::uint64_t& rng, std::uint64_t& steps) {
  using Simplex = typename Impl::Simplex;
  using Stored = typename Impl::Simplices::value_type;
  Simplex start;
  if (impl.dt.dimension() == Impl::kFullDimension) {
    if (hint != nullptr && epoch == impl.epoch) {
      start =
          Impl::Simplices::s_iterator_to(*const_cast<Stored*>(static_cast<const Stored*>(hint)));
    } else {
      start = impl.Start();
    }
  }
  Simplex last;
  Location loc = impl.Locate(q, start, rng, &last, &steps);
  hint = last == Simplex() ? nullptr : &*last;
  epoch = impl.epoch;
  return loc;
}

// Nearest samples to p: from the vertex of q's location over the whole Delaunay graph.
template <typename Impl>
std::vector<SampleId> NearestSamples(const Impl& impl, const Location& loc,
                                     const typename Impl::Point& p, std::size_t k) {
  using VH = typename Impl::VH;
  const VH start = impl.ids.vertex(loc.ids[0], Impl::kName, "nearest");
  return NearestOnGraph(
      start, k, [&](VH v) { return CGAL::squared_distance(v->point(), p); },
      [&](VH v, const auto& fn) { impl.ForNeighbours(v, fn, false); },
      [](VH v) { return v->info(); });
}

template <typename DT, typename BoundaryPiece, typename Position>
std::vector<Edge> EuclideanState<DT, BoundaryPiece, Position>::Edges() const {
  if (this->dt.dimension() < 1) return {};
  return SortedEdges(this->dt.finite_edges_begin(), this->dt.finite_edges_end());
}

template <typename DT, typename BoundaryPiece, typename Position>
Location EuclideanState<DT, BoundaryPiece, Position>::OneSample(const Point& q) const {
  const VH v = this->dt.finite_vertices_begin();
  return OneSampleLocation(v->info(), v->point() == q, (ToVec(v->point()) - ToVec(q)).norm());
}

// The public members, defined once for the three spaces (each instantiates them explicitly).
template <typename I, typename P, typename S>
DelaunaySpace<I, P, S>::DelaunaySpace() : impl_(std::make_unique<I>()) {}
template <typename I, typename P, typename S>
DelaunaySpace<I, P, S>::~DelaunaySpace() = default;
template <typename I, typename P, typename S>
DelaunaySpace<I, P, S>::DelaunaySpace(DelaunaySpace&&) noexcept = default;
template <typename I, typename P, typename S>
DelaunaySpace<I, P, S>& DelaunaySpace<I, P, S>::operator=(DelaunaySpace&&) noexcept = default;

template <typename I, typename P, typename S>
SampleId DelaunaySpace<I, P, S>::insert(SampleId id, const P& position) {
  return InsertSample(*impl_, id, position);
}
template <typename I, typename P, typename S>
std::vector<DuplicateMerge> DelaunaySpace<I, P, S>::insert(std::span<const S> samples) {
  return InsertSamples(*impl_, samples);
}
template <typename I, typename P, typename S>
void DelaunaySpace<I, P, S>::remove(SampleId id) {
  RemoveSample(*impl_, id);
}
template <typename I, typename P, typename S>
std::vector<SampleId> DelaunaySpace<I, P, S>::collapse(SampleId u, SampleId v) {
  return CollapseSamples(*impl_, u, v);
}

template <typename I, typename P, typename S>
std::size_t DelaunaySpace<I, P, S>::sampleCount() const {
  return impl_->ids.sampleCount();
}
template <typename I, typename P, typename S>
std::size_t DelaunaySpace<I, P, S>::vertexCount() const {
  return impl_->dt.number_of_vertices();
}
template <typename I, typename P, typename S>
bool DelaunaySpace<I, P, S>::contains(SampleId id) const {
  return impl_->ids.has(id);
}
template <typename I, typename P, typename S>
P DelaunaySpace<I, P, S>::position(SampleId id) const {
  return I::PositionOf(impl_->ids.vertex(id, I::kName, "position")->point());
}
template <typename I, typename P, typename S>
SampleId DelaunaySpace<I, P, S>::vertexOf(SampleId id) const {
  return impl_->ids.ownerOf(id, I::kName, "vertexOf");
}
template <typename I, typename P, typename S>
std::vector<DuplicateMerge> DelaunaySpace<I, P, S>::duplicates() const {
  return impl_->ids.merges();
}
template <typename I, typename P, typename S>
int DelaunaySpace<I, P, S>::dimension() const {
  return impl_->Dimension();
}

template <typename I, typename P, typename S>
std::vector<SampleId> DelaunaySpace<I, P, S>::neighbours(SampleId id) const {
  return SortedNeighbours(*impl_, id);
}
template <typename I, typename P, typename S>
std::vector<Edge> DelaunaySpace<I, P, S>::edges() const {
  return impl_->Edges();
}

template <typename I, typename P, typename S>
Location DelaunaySpace<I, P, S>::locate(const P& q) const {
  return LocateUnhinted(*impl_, I::Query(q));
}
template <typename I, typename P, typename S>
std::vector<SampleId> DelaunaySpace<I, P, S>::nearest(const P& q, std::size_t k) const {
  if (impl_->dt.number_of_vertices() == 0) return {};
  return NearestSamples(*impl_, locate(q), I::Target(q), k);
}
template <typename I, typename P, typename S>
bool DelaunaySpace<I, P, S>::isValid() const {
  return impl_->dt.is_valid();
}

template <typename Space, typename P>
Location SpaceLocator<Space, P>::locate(const P& q) {
  using I = typename Space::Impl;
  return LocateHinted(*space_->impl_, I::Query(q), hint_, epoch_, rng_, steps_);
}

}  // namespace soi::nav::detail
