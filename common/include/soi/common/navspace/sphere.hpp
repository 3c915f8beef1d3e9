// Delaunay triangulation of view directions on the unit sphere (VDTM: one sample per camera
// direction around an object).
//
// Built on CGAL's Delaunay_triangulation_on_sphere_2 with exact predicates (the CGAL types stay
// behind the pimpl). Directions of any non-zero length are accepted and stored normalised;
// directions closer than CGAL's on-sphere resolution (about 1e-7 of the radius apart) merge like
// duplicates (see DuplicateMerge). Cameras circling an object at one height put every sample on
// one circle (co-circular everywhere): with nothing off that circle the space is degenerate
// (dimension 1) and queries interpolate along its arcs. When the directions leave part of the
// sphere uncovered (objects on a floor), queries there are clamped to the nearest boundary arc.
//
// Weights: a query direction q inside triangle (a, b, c) gets the barycentric coordinates of the
// gnomonic projection of q onto the triangle's plane, i.e. w_a : w_b : w_c =
// det(q, b, c) : det(a, q, c) : det(a, b, q), normalised. On an arc (a, b) the same formula with
// the third weight 0. Clamp distances are angles in radians.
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

struct SphereSample {
  SampleId id = kNoSample;
  geom::Vec3d position = geom::Vec3d::Zero();
};

class SphereLocator;

class SphereDelaunay {
 public:
  SphereDelaunay();
  ~SphereDelaunay();
  SphereDelaunay(SphereDelaunay&&) noexcept;
  SphereDelaunay& operator=(SphereDelaunay&&) noexcept;
  SphereDelaunay(const SphereDelaunay&) = delete;
  SphereDelaunay& operator=(const SphereDelaunay&) = delete;

  // Inserts one sample; returns the id owning its vertex (`id` itself unless it duplicates an
  // existing position). Throws std::invalid_argument for a used id or a non-finite position.
  SampleId insert(SampleId id, const geom::Vec3d& position);
  // Inserts many samples (spatially sorted, so much faster than one by one); returns the
  // duplicates merged by this call. Throws std::invalid_argument (naming the index) as above;
  // then nothing was inserted.
  std::vector<DuplicateMerge> insert(std::span<const SphereSample> samples);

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

  // -1 empty, 0 one direction, 1 two directions or all on one circle, 2 otherwise.
  int dimension() const;
  bool degenerate() const { return dimension() < 2; }

  // Delaunay neighbours of a sample's vertex (the owning ids), sorted ascending.
  std::vector<SampleId> neighbours(SampleId id) const;
  std::vector<Edge> edges() const;          // sorted
  std::vector<Triangle> triangles() const;  // finite triangles (empty when degenerate)

  // Locates `q`, walking from a fixed triangle (no hint); see SphereLocator for coherent queries.
  Location locate(const geom::Vec3d& q) const;
  // The k samples nearest to q (vertex owners, nearest first, ties by id).
  std::vector<SampleId> nearest(const geom::Vec3d& q, std::size_t k) const;

  // CGAL's structural and Delaunay validity check.
  bool isValid() const;

  struct Impl;

 private:
  friend class SphereLocator;
  std::unique_ptr<Impl> impl_;
};

// Point location that walks from the triangle found by the previous query (viewer motion is
// coherent, so most walks are a step or two). One per viewer; bound to one thread at a time.
// The SphereDelaunay must outlive the locator and stay at its address; a modification of it only
// makes the next query start afresh.
class SphereLocator {
 public:
  explicit SphereLocator(const SphereDelaunay& space);
  Location locate(const geom::Vec3d& q);
  // Triangles visited by the walks so far (a measure of coherence).
  std::uint64_t stepsWalked() const { return steps_; }

 private:
  const SphereDelaunay* space_;
  const void* hint_ = nullptr;  // the last face, valid while epoch_ matches the space's
  std::uint64_t epoch_ = 0;
  std::uint64_t rng_ = 0x9E3779B97F4A7C15ull;
  std::uint64_t steps_ = 0;
};

}  // namespace soi::nav
