// Delaunay tetrahedralisation of spacetime (spacetime tetrahedra: camera parameter(s) x time,
// one sample per video frame).
//
// Built on CGAL's Delaunay_triangulation_3 with exact predicates (the CGAL types stay behind the
// pimpl). Synchronised cameras put frames on exact time planes (coplanar quintuples everywhere),
// which is normal here. Duplicates are merged (see DuplicateMerge). A coplanar or collinear set
// is a degenerate space: queries interpolate on its triangles or segments (nearest point, found
// by a scan over them), flagged `degenerate`.
//
// Thread-safety: modifications (insert, remove, collapse) need exclusive access. Const member
// functions may run concurrently with each other, and so may Locators, one per thread, while no
// thread modifies the triangulation.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "soi/common/geometry/transform.hpp"
#include "soi/common/navspace/types.hpp"

namespace soi::nav {

struct Sample3 {
  SampleId id = kNoSample;
  geom::Vec3d position = geom::Vec3d::Zero();
};

class Locator3;

class Delaunay3 {
 public:
  Delaunay3();
  ~Delaunay3();
  Delaunay3(Delaunay3&&) noexcept;
  Delaunay3& operator=(Delaunay3&&) noexcept;
  Delaunay3(const Delaunay3&) = delete;
  Delaunay3& operator=(const Delaunay3&) = delete;

  // Inserts one sample; returns the id owning its vertex (`id` itself unless it duplicates an
  // existing position). Throws std::invalid_argument for a used id or a non-finite position.
  SampleId insert(SampleId id, const geom::Vec3d& position);
  // Inserts many samples (spatially sorted, so much faster than one by one); returns the
  // duplicates merged by this call. Throws std::invalid_argument (naming the index) as above;
  // then nothing was inserted.
  std::vector<DuplicateMerge> insert(std::span<const Sample3> samples);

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
  geom::Vec3d position(SampleId id) const;         // throws std::invalid_argument for an unknown id
  SampleId vertexOf(SampleId id) const;            // id owning the vertex of `id`
  std::vector<DuplicateMerge> duplicates() const;  // every alias, sorted by alias id

  // -1 empty, 0 one position, 1 all collinear, 2 all coplanar, 3 otherwise.
  int dimension() const;
  bool degenerate() const { return dimension() < 3; }

  // Delaunay neighbours of a sample's vertex (the owning ids), sorted ascending.
  std::vector<SampleId> neighbours(SampleId id) const;
  std::vector<Edge> edges() const;              // sorted
  std::vector<Tetrahedron> tetrahedra() const;  // finite tetrahedra (empty when degenerate)

  // Locates `q`, walking from a fixed hull cell (no hint); see Locator3 for coherent queries.
  Location locate(const geom::Vec3d& q) const;
  // The k samples nearest to q (vertex owners, nearest first, ties by id).
  std::vector<SampleId> nearest(const geom::Vec3d& q, std::size_t k) const;

  // CGAL's structural and Delaunay validity check.
  bool isValid() const;

  struct Impl;

 private:
  friend class Locator3;
  std::unique_ptr<Impl> impl_;
};

// Point location that walks from the tetrahedron found by the previous query (viewer motion is
// coherent, so most walks are a step or two). One per viewer; bound to one thread at a time.
// The Delaunay3 must outlive the locator and stay at its address; a modification of it only
// makes the next query start afresh.
class Locator3 {
 public:
  explicit Locator3(const Delaunay3& space);
  Location locate(const geom::Vec3d& q);
  // Tetrahedra visited by the walks so far (a measure of coherence).
  std::uint64_t stepsWalked() const { return steps_; }

 private:
  const Delaunay3* space_;
  const void* hint_ = nullptr;  // the last cell, valid while epoch_ matches the space's
  std::uint64_t epoch_ = 0;
  std::uint64_t rng_ = 0x9E3779B97F4A7C15ull;
  std::uint64_t steps_ = 0;
};

}  // namespace soi::nav
