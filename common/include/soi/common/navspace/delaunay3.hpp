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

#include <vector>

#include "soi/common/geometry/transform.hpp"
#include "soi/common/navspace/delaunay_space.hpp"
#include "soi/common/navspace/types.hpp"

namespace soi::nav {

struct Sample3 {
  SampleId id = kNoSample;
  geom::Vec3d position = geom::Vec3d::Zero();
};

namespace detail {
struct Delaunay3Impl;
}  // namespace detail

// The shared members (insertion, removal, collapse, ids, neighbours, edges, locate, nearest,
// isValid) are documented in delaunay_space.hpp. dimension(): -1 empty, 0 one position, 1 all
// collinear, 2 all coplanar, 3 otherwise.
class Delaunay3 : public detail::DelaunaySpace<detail::Delaunay3Impl, geom::Vec3d, Sample3> {
 public:
  bool degenerate() const { return dimension() < 3; }
  std::vector<Tetrahedron> tetrahedra() const;  // finite tetrahedra (empty when degenerate)
};

// Point location that walks from the tetrahedron found by the previous query (viewer motion is
// coherent, so most walks are a step or two); locate() and stepsWalked() (tetrahedra
// visited) as in detail::SpaceLocator. One per viewer; bound to one thread at a time. The
// Delaunay3 must outlive the locator and stay at its address; a modification of it only
// makes the next query start afresh.
class Locator3 : public detail::SpaceLocator<Delaunay3, geom::Vec3d> {
 public:
  using SpaceLocator::SpaceLocator;
};

extern template class detail::DelaunaySpace<detail::Delaunay3Impl, geom::Vec3d, Sample3>;
extern template class detail::SpaceLocator<Delaunay3, geom::Vec3d>;

}  // namespace soi::nav
