// Private helpers shared by the three navigation spaces; no CGAL in here.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <queue>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "soi/common/geometry/transform.hpp"
#include "soi/common/navspace/types.hpp"

namespace soi::nav::detail {

// Which sample owns each vertex and which samples are aliases of an owner.
template <typename VertexHandle>
class IdRegistry {
 public:
  bool has(SampleId id) const { return owners_.count(id) != 0 || alias_owner_.count(id) != 0; }
  bool isOwner(SampleId id) const { return owners_.count(id) != 0; }
  std::size_t sampleCount() const { return owners_.size() + alias_owner_.size(); }

  // `space` and `op` name the caller in the message for an unknown id ("Delaunay2::remove").
  SampleId ownerOf(SampleId id, const char* space, const char* op) const {
    if (owners_.count(id) != 0) return id;
    auto it = alias_owner_.find(id);
    if (it == alias_owner_.end()) {
      throw std::invalid_argument(std::string(space) + "::" + op + ": no sample with id " +
                                  std::to_string(id));
    }
    return it->second;
  }
  VertexHandle vertex(SampleId id, const char* space, const char* op) const {
    return owners_.at(ownerOf(id, space, op));
  }
  void addOwner(SampleId id, VertexHandle v) { owners_[id] = v; }
  void addAlias(SampleId alias, SampleId owner) {
    alias_owner_[alias] = owner;
    aliases_[owner].push_back(alias);
  }
  const std::vector<SampleId>* aliasesOf(SampleId owner) const {
    auto it = aliases_.find(owner);
    return it == aliases_.end() ? nullptr : &it->second;
  }

  // Drops one sample. Returns the id now owning its vertex, or kNoSample when the vertex has no
  // sample left (the caller removes it from the triangulation).
  SampleId drop(SampleId id) {
    auto a = alias_owner_.find(id);
    if (a != alias_owner_.end()) {
      const SampleId owner = a->second;
      alias_owner_.erase(a);
      auto& list = aliases_[owner];
      list.erase(std::find(list.begin(), list.end(), id));
      if (list.empty()) aliases_.erase(owner);
      return owner;
    }
    auto o = owners_.find(id);
    if (o == owners_.end()) {
      throw std::invalid_argument("navspace: no sample with id " + std::to_string(id));
    }
    const VertexHandle v = o->second;
    owners_.erase(o);
    auto al = aliases_.find(id);
    if (al == aliases_.end()) return kNoSample;
    // The earliest alias takes the vertex over; the others follow it.
    std::vector<SampleId> rest = std::move(al->second);
    aliases_.erase(al);
    const SampleId heir = rest.front();
    rest.erase(rest.begin());
    alias_owner_.erase(heir);
    owners_[heir] = v;
    for (SampleId r : rest) alias_owner_[r] = heir;
    if (!rest.empty()) aliases_[heir] = std::move(rest);
    return heir;
  }

  // Deals one vertex out again: `group` lists its owner and all its aliases, in any order;
  // group[0] becomes the owner and the rest its aliases, earliest first, in the order given.
  void regroup(const std::vector<SampleId>& group) {
    const SampleId owner = group.front();
    const auto a = alias_owner_.find(owner);
    const SampleId old = a == alias_owner_.end() ? owner : a->second;
    const VertexHandle v = owners_.at(old);
    owners_.erase(old);
    aliases_.erase(old);
    alias_owner_.erase(owner);
    owners_[owner] = v;
    std::vector<SampleId> rest(group.begin() + 1, group.end());
    for (SampleId r : rest) alias_owner_[r] = owner;
    if (!rest.empty()) aliases_[owner] = std::move(rest);
  }

  std::vector<DuplicateMerge> merges() const {
    std::vector<DuplicateMerge> out;
    out.reserve(alias_owner_.size());
    for (const auto& [alias, owner] : alias_owner_) out.push_back({alias, owner});
    std::sort(out.begin(), out.end(),
              [](const DuplicateMerge& x, const DuplicateMerge& y) { return x.alias < y.alias; });
    return out;
  }

 private:
  std::unordered_map<SampleId, VertexHandle> owners_;
  std::unordered_map<SampleId, SampleId> alias_owner_;
  std::unordered_map<SampleId, std::vector<SampleId>> aliases_;  // in the order they came
};

// xorshift64*: picks the first edge a walk step tests, so that walks terminate on any
// triangulation (stochastic walk) while staying reproducible.
inline std::uint32_t NextRandom(std::uint64_t& s) {
  s ^= s >> 12;
  s ^= s << 25;
  s ^= s >> 27;
  return static_cast<std::uint32_t>((s * 0x2545F4914F6CDD1Dull) >> 32);
}

// Turns raw (unnormalised) weights into the final ones: entries the exact predicates put on a
// boundary (`zero`) become exactly 0, round-off negatives become 0, the rest is renormalised and
// the largest weight absorbs the residual so the sum is 1 to the last bit or so.
inline void FinishWeights(Location& loc, const double* raw, const bool* zero, int n) {
  loc.size = n;
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double w = zero[i] || !(raw[i] > 0.0) ? 0.0 : raw[i];
    loc.weights[static_cast<std::size_t>(i)] = w;
    sum += w;
  }
  if (!(sum > 0.0) || !std::isfinite(sum)) {
    // Every raw weight rounded to zero (a sliver): fall back to the vertices not excluded.
    int live = 0;
    for (int i = 0; i < n; ++i) live += zero[i] ? 0 : 1;
    for (int i = 0; i < n; ++i) {
      loc.weights[static_cast<std::size_t>(i)] = zero[i] ? 0.0 : 1.0 / std::max(live, 1);
    }
    sum = 1.0;
  }
  int largest = 0;
  for (int i = 0; i < n; ++i) {
    auto& w = loc.weights[static_cast<std::size_t>(i)];
    w /= sum;
    if (w > loc.weights[static_cast<std::size_t>(largest)]) largest = i;
  }
  double others = 0.0;
  for (int i = 0; i < n; ++i) {
    if (i != largest) others += loc.weights[static_cast<std::size_t>(i)];
  }
  loc.weights[static_cast<std::size_t>(largest)] = 1.0 - others;
}

// Kind of an in-hull location from the number of vertices with non-zero weight.
inline LocateKind KindFromSupport(int support, int simplex_size) {
  if (support <= 1) return LocateKind::kOnVertex;
  if (support == 2) return LocateKind::kOnEdge;
  if (support == 3 && simplex_size == 4) return LocateKind::kOnFacet;
  return LocateKind::kInside;
}

// Nearest point of segment [a, b] to q as the parameter t in [0, 1] (p = a + t (b - a)).
template <typename V>
double ClosestOnSegment(const V& q, const V& a, const V& b) {
  const V d = b - a;
  const double dd = d.squaredNorm();
  if (!(dd > 0.0)) return 0.0;
  return std::clamp((q - a).dot(d) / dd, 0.0, 1.0);
}

// Nearest point of triangle abc to q as barycentric weights (region tests of the closest-point
// construction on the Voronoi regions of the triangle's features).
inline std::array<double, 3> ClosestOnTriangle(const geom::Vec3d& q, const geom::Vec3d& a,
                                               const geom::Vec3d& b, const geom::Vec3d& c) {
  const geom::Vec3d ab = b - a, ac = c - a, ap = q - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const geom::Vec3d bp = q - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const geom::Vec3d cp = q - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(denom > 0.0)) return {1, 0, 0};
  const double v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

// k nearest vertices to a query over a Delaunay graph. Greedy descent from `start` reaches the
// nearest vertex (in a Delaunay graph some neighbour is closer unless the vertex is nearest);
// then the i-th nearest is adjacent to one of the first i-1 (shrink the query's disk through it
// towards it until it is empty), so a best-first expansion lists them in order.
template <typename VH, typename Dist, typename ForNeighbours, typename IdOf>
std::vector<SampleId> NearestOnGraph(VH start, std::size_t k, Dist dist, ForNeighbours for_nbrs,
                                     IdOf id_of) {
  std::vector<SampleId> out;
  if (k == 0) return out;
  VH cur = start;
  double dcur = dist(cur);
  for (bool improved = true; improved;) {
    improved = false;
    VH best = cur;
    double dbest = dcur;
    for_nbrs(cur, [&](VH n) {
      const double dn = dist(n);
      if (dn < dbest || (dn == dbest && id_of(n) < id_of(best))) {
        best = n;
        dbest = dn;
      }
    });
    if (best != cur) {
      cur = best;
      dcur = dbest;
      improved = true;
    }
  }
  struct Item {
    double d;
    SampleId id;
    VH v;
    bool operator>(const Item& o) const { return d != o.d ? d > o.d : id > o.id; }
  };
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  std::unordered_set<SampleId> seen;
  heap.push({dcur, id_of(cur), cur});
  seen.insert(id_of(cur));
  while (!heap.empty() && out.size() < k) {
    const Item top = heap.top();
    heap.pop();
    out.push_back(top.id);
    for_nbrs(top.v, [&](VH n) {
      if (seen.insert(id_of(n)).second) heap.push({dist(n), id_of(n), n});
    });
  }
  return out;
}

inline void CheckFinite(const double* v, int n, const char* what, std::size_t index) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) {
      throw std::invalid_argument(std::string(what) + ": sample " + std::to_string(index) +
                                  " has a non-finite coordinate " + std::to_string(i));
    }
  }
}

}  // namespace soi::nav::detail
