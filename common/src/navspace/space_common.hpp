// Private: the CGAL-side logic the three navigation spaces share, written once as templates on
// each space's implementation (its triangulation, handles and point type). Only the CGAL
// translation units include this.
//
// An implementation `Impl` (derived from SpaceState) provides:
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
  SampleId a, b;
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
  constexpr int n = static_cast<int>(std::tuple_size_v<decltype(Out::ids)>);
  std::vector<Out> out;
  std::unordered_map<const void*, std::int64_t> index;
  for (It s = begin; s != end; ++s) {
    index[&*s] = static_cast<std::int64_t>(out.size());
    Out t;
    for (int i = 0; i < n; ++i) t.ids[static_cast<std::size_t>(i)] = s->vertex(i)->info();
    out.push_back(t);
  }
  std::size_t k = 0;
  for (It s = begin; s != end; ++s, ++k) {
    for (int i = 0; i < n; ++i) {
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
