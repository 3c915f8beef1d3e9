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

#include <vector>

#include "soi/common/geometry/transform.hpp"
#include "soi/common/navspace/delaunay_space.hpp"
#include "soi/common/navspace/types.hpp"

namespace soi::nav {

struct SphereSample {
  SampleId id = kNoSample;
  geom::Vec3d position = geom::Vec3d::Zero();
};

namespace detail {
struct SphereDelaunayImpl;
}  // namespace detail

// The shared members (insertion, removal, collapse, ids, neighbours, edges, locate, nearest,
// isValid) are documented in delaunay_space.hpp. dimension(): -1 empty, 0 one direction, 1 two
// directions or all on one circle, 2 otherwise.
class SphereDelaunay
    : public detail::DelaunaySpace<detail::SphereDelaunayImpl, geom::Vec3d, SphereSample> {
 public:
  bool degenerate() const { return dimension() < 2; }
  std::vector<Triangle> triangles() const;  // finite triangles (empty when degenerate)
};

// Point location that walks from the triangle found by the previous query (viewer motion is
// coherent, so most walks are a step or two); locate() and stepsWalked() (triangles
// visited) as in detail::SpaceLocator. One per viewer; bound to one thread at a time. The
// SphereDelaunay must outlive the locator and stay at its address; a modification of it only
// makes the next query start afresh.
class SphereLocator : public detail::SpaceLocator<SphereDelaunay, geom::Vec3d> {
 public:
  using SpaceLocator::SpaceLocator;
};

extern template class detail::DelaunaySpace<detail::SphereDelaunayImpl, geom::Vec3d, SphereSample>;
extern template class detail::SpaceLocator<SphereDelaunay, geom::Vec3d>;

}  // namespace soi::nav
