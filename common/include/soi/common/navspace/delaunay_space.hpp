// The interface the three navigation spaces share (Delaunay2, SphereDelaunay, Delaunay3): one
// class template over the private implementation, the position type and the sample record, and
// one for their locators. Their members are defined in the spaces' translation units, which
// instantiate them explicitly; use the spaces, not these templates.
//
// Thread-safety: modifications (insert, remove, collapse) need exclusive access. Const member
// functions may run concurrently with each other, and so may locators, one per thread, while no
// thread modifies the triangulation.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "soi/common/navspace/types.hpp"

namespace soi::nav::detail {

template <typename Space, typename Position>
class SpaceLocator;

template <typename ImplT, typename Position, typename SampleT>
class DelaunaySpace {
 public:
  using Impl = ImplT;

  DelaunaySpace();
  ~DelaunaySpace();
  DelaunaySpace(DelaunaySpace&&) noexcept;
  DelaunaySpace& operator=(DelaunaySpace&&) noexcept;
  DelaunaySpace(const DelaunaySpace&) = delete;
  DelaunaySpace& operator=(const DelaunaySpace&) = delete;

  // Inserts one sample; returns the id owning its vertex (`id` itself unless it duplicates an
  // existing position). Throws std::invalid_argument for a used id or a non-finite position.
  SampleId insert(SampleId id, const Position& position);
  // Inserts many samples (spatially sorted, so much faster than one by one); returns the
  // duplicates merged by this call. Throws std::invalid_argument (naming the index) as above;
  // then nothing was inserted.
  std::vector<DuplicateMerge> insert(std::span<const SampleT> samples);

  // Removes one sample. If other samples share its vertex the vertex stays, owned by the earliest
  // of them; otherwise the vertex goes and its hole is retriangulated. Throws
  // std::invalid_argument for an unknown id.
  void remove(SampleId id);
  // Half-edge collapse u -> v (compression tree): removes u's vertex with every sample on it,
  // keeping v. u and v must be Delaunay neighbours. Returns the ids removed (u first).
  std::vector<SampleId> collapse(SampleId u, SampleId v);

  std::size_t sampleCount() const;  // samples, aliases included
  std::size_t vertexCount() const;  // distinct positions
  bool contains(SampleId id) const;
  Position position(SampleId id) const;            // throws std::invalid_argument for an unknown id
  SampleId vertexOf(SampleId id) const;            // id owning the vertex of `id`
  std::vector<DuplicateMerge> duplicates() const;  // every alias, sorted by alias id

  // -1 empty, 0 one position, up to the space's own dimension (see each space).
  int dimension() const;

  // Delaunay neighbours of a sample's vertex (the owning ids), sorted ascending.
  std::vector<SampleId> neighbours(SampleId id) const;
  std::vector<Edge> edges() const;  // sorted

  // Locates `q`, walking from a fixed simplex (no hint); a locator serves coherent queries.
  Location locate(const Position& q) const;
  // The k samples nearest to q (vertex owners, nearest first, ties by id).
  std::vector<SampleId> nearest(const Position& q, std::size_t k) const;

  // CGAL's structural and Delaunay validity check.
  bool isValid() const;

 protected:
  std::unique_ptr<ImplT> impl_;

 private:
  template <typename, typename>
  friend class SpaceLocator;
};

// Point location that walks from the simplex found by the previous query (viewer motion is
// coherent, so most walks are a step or two). One per viewer; bound to one thread at a time.
// The space must outlive the locator and stay at its address; a modification of it only makes
// the next query start afresh.
template <typename Space, typename Position>
class SpaceLocator {
 public:
  explicit SpaceLocator(const Space& space) : space_(&space) {}
  Location locate(const Position& q);
  // Simplices visited by the walks so far (a measure of coherence).
  std::uint64_t stepsWalked() const { return steps_; }

 private:
  const Space* space_;
  const void* hint_ = nullptr;  // the last simplex, valid while epoch_ matches the space's
  std::uint64_t epoch_ = 0;
  std::uint64_t rng_ = 0x9E3779B97F4A7C15ull;
  std::uint64_t steps_ = 0;
};

}  // namespace soi::nav::detail
