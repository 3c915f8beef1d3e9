// Delaunay triangulation of the capture plane (sea of images: one sample per image viewpoint).
//
// Built on CGAL's Delaunay_triangulation_2 with exact predicates (the CGAL types stay behind the
// pimpl). Exact grids (every quadruple co-circular), collinear and duplicate input are normal
// here: duplicates are merged (see DuplicateMerge), an all-collinear set is a degenerate space in
// which queries interpolate along the segment chain.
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

struct Sample2 {
  SampleId id = kNoSample;
  geom::Vec2d position = geom::Vec2d::Zero();
};

namespace detail {
struct Delaunay2Impl;
}  // namespace detail

// The shared members (insertion, removal, collapse, ids, neighbours, edges, locate, nearest,
// isValid) are documented in delaunay_space.hpp. dimension(): -1 empty, 0 one position, 1 all
// collinear, 2 otherwise.
class Delaunay2 : public detail::DelaunaySpace<detail::Delaunay2Impl, geom::Vec2d, Sample2> {
 public:
  bool degenerate() const { return dimension() < 2; }
  std::vector<Triangle> triangles() const;  // finite triangles (empty when degenerate)
};

// Point location that walks from the triangle found by the previous query (viewer motion is
// coherent, so most walks are a step or two); locate() and stepsWalked() (triangles
// visited) as in detail::SpaceLocator. One per viewer; bound to one thread at a time. The
// Delaunay2 must outlive the locator and stay at its address; a modification of it only
// makes the next query start afresh.
class Locator2 : public detail::SpaceLocator<Delaunay2, geom::Vec2d> {
 public:
  using SpaceLocator::SpaceLocator;
};

extern template class detail::DelaunaySpace<detail::Delaunay2Impl, geom::Vec2d, Sample2>;
extern template class detail::SpaceLocator<Delaunay2, geom::Vec2d>;

}  // namespace soi::nav
