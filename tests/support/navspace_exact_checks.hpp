// Independent checks of navspace results with CGAL's exact predicates, written against the
// public API only (snapshots and positions), so they share no code with the triangulations.
#pragma once

#include <string>
#include <vector>

#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/navspace/delaunay3.hpp"
#include "soi/common/navspace/sphere.hpp"

namespace soi::nav::testing {

// Every triangle is counter-clockwise and no sample lies strictly inside its circumcircle
// (samples near each triangle found through a bucket grid). Returns "" or what failed.
std::string CheckEmptyCircles(const Delaunay2& dt);
// Every tetrahedron is positively oriented and no sample lies strictly inside its circumsphere.
std::string CheckEmptySpheres(const Delaunay3& dt);
// Every triangle is positively oriented around the centre and no sample lies strictly inside
// its circumcircle on the sphere (the cap beyond the triangle's plane).
std::string CheckEmptyCaps(const SphereDelaunay& dt);

// Checks locations against a snapshot of one state of a space: for an in-hull result the simplex
// contains q (exact orientations, zero exactly where the weight is 0, kind matching), weights sum
// to 1 and reproduce q; for a clamped result q is outside the hull (exact, by testing every
// simplex) and the clamp distance is the distance to the hull. check() returns "" or what failed.
class Checker2 {
 public:
  explicit Checker2(const Delaunay2& dt);
  std::string check(const geom::Vec2d& q, const Location& loc) const;

 private:
  const Delaunay2& dt_;
  std::vector<geom::Vec2d> hull_;  // counter-clockwise
};

class Checker3 {
 public:
  explicit Checker3(const Delaunay3& dt);
  std::string check(const geom::Vec3d& q, const Location& loc) const;

 private:
  const Delaunay3& dt_;
  std::vector<Tetrahedron> tets_;
  std::vector<std::array<geom::Vec3d, 3>> hull_;
};

class CheckerSphere {
 public:
  explicit CheckerSphere(const SphereDelaunay& dt);
  std::string check(const geom::Vec3d& q, const Location& loc) const;

 private:
  const SphereDelaunay& dt_;
  std::vector<Triangle> tris_;
  std::vector<std::array<geom::Vec3d, 2>> boundary_;
};

}  // namespace soi::nav::testing
