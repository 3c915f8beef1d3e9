#include "navspace_exact_checks.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/convex_hull_2.h>

#include <cmath>
#include <map>
#include <sstream>

namespace soi::nav::testing {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using P2 = K::Point_2;
using P3 = K::Point_3;
using geom::Vec2d;
using geom::Vec3d;

P2 ToP(const Vec2d& v) {
  return {v.x(), v.y()};
}
P3 ToP(const Vec3d& v) {
  return {v.x(), v.y(), v.z()};
}

std::string Ids(const Location& loc) {
  std::ostringstream os;
  os << LocateKindName(loc.kind) << " [";
  for (int i = 0; i < loc.size; ++i) {
    os << loc.ids[static_cast<std::size_t>(i)] << ":" << loc.weights[static_cast<std::size_t>(i)]
       << (i + 1 < loc.size ? ", " : "");
  }
  os << "]";
  return os.str();
}

std::string CheckWeights(const Location& loc) {
  double sum = 0.0;
  for (int i = 0; i < loc.size; ++i) {
    const double w = loc.weights[static_cast<std::size_t>(i)];
    if (!(w >= -1e-12)) return "negative weight in " + Ids(loc);
    sum += w;
  }
  if (!(std::abs(sum - 1.0) <= 1e-12)) return "weights do not sum to 1 in " + Ids(loc);
  return "";
}

// Kind expected from the number of non-zero weights of an in-hull simplex of `size` vertices.
LocateKind Expected(int support, int size) {
  if (support == 1) return LocateKind::kOnVertex;
  if (support == 2) return LocateKind::kOnEdge;
  if (support == 3 && size == 4) return LocateKind::kOnFacet;
  return LocateKind::kInside;
}

double SegmentDistance(const Vec3d& q, const Vec3d& a, const Vec3d& b) {
  const Vec3d d = b - a;
  const double t = std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + t * d - q).norm();
}

double TriangleDistance(const Vec3d& q, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  // In the plane when the projection falls inside, otherwise on one of the edges.
  const Vec3d n = (b - a).cross(c - a).normalized();
  const Vec3d p = q - n.dot(q - a) * n;
  const bool in = (b - a).cross(p - a).dot(n) >= 0 && (c - b).cross(p - b).dot(n) >= 0 &&
                  (a - c).cross(p - c).dot(n) >= 0;
  if (in) return std::abs(n.dot(q - a));
  return std::min({SegmentDistance(q, a, b), SegmentDistance(q, b, c), SegmentDistance(q, c, a)});
}

}  // namespace

std::string CheckEmptyCircles(const Delaunay2& dt) {
  const auto tris = dt.triangles();
  std::vector<SampleId> owners;
  std::vector<Vec2d> pos;
  for (const auto& t : tris) {
    for (SampleId id : t.ids) owners.push_back(id);
  }
  std::sort(owners.begin(), owners.end());
  owners.erase(std::unique(owners.begin(), owners.end()), owners.end());
  if (owners.size() != dt.vertexCount() && !tris.empty()) return "triangles miss some vertices";
  // Bucket grid over the samples, so each circumcircle is tested against the samples near it.
  Vec2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (SampleId id : owners) {
    pos.push_back(dt.position(id));
    lo = lo.cwiseMin(pos.back());
    hi = hi.cwiseMax(pos.back());
  }
  const int nb = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(owners.size()) / 2)));
  const Vec2d cell = ((hi - lo) / nb).cwiseMax(Vec2d(1e-300, 1e-300));
  std::map<std::pair<int, int>, std::vector<std::size_t>> buckets;
  auto key = [&](const Vec2d& p) {
    return std::pair<int, int>(std::clamp(static_cast<int>((p.x() - lo.x()) / cell.x()), 0, nb),
                               std::clamp(static_cast<int>((p.y() - lo.y()) / cell.y()), 0, nb));
  };
  for (std::size_t i = 0; i < pos.size(); ++i) buckets[key(pos[i])].push_back(i);
  for (const auto& t : tris) {
    const P2 a = ToP(dt.position(t.ids[0])), b = ToP(dt.position(t.ids[1])),
             c = ToP(dt.position(t.ids[2]));
    if (CGAL::orientation(a, b, c) != CGAL::POSITIVE) return "a triangle is not counter-clockwise";
    const P2 cc = CGAL::circumcenter(a, b, c);
    const double r = std::sqrt(CGAL::squared_distance(cc, a)) * (1 + 1e-9) + 1e-12;
    const auto k0 = key(Vec2d(cc.x() - r, cc.y() - r)), k1 = key(Vec2d(cc.x() + r, cc.y() + r));
    for (int i = k0.first; i <= k1.first; ++i) {
      for (int j = k0.second; j <= k1.second; ++j) {
        auto it = buckets.find({i, j});
        if (it == buckets.end()) continue;
        for (std::size_t s : it->second) {
          if (CGAL::side_of_oriented_circle(a, b, c, ToP(pos[s])) == CGAL::ON_POSITIVE_SIDE) {
            return "sample " + std::to_string(owners[s]) + " lies inside the circumcircle of (" +
                   std::to_string(t.ids[0]) + ", " + std::to_string(t.ids[1]) + ", " +
                   std::to_string(t.ids[2]) + ")";
          }
        }
      }
    }
  }
  return "";
}

std::string CheckEmptySpheres(const Delaunay3& dt) {
  const auto tets = dt.tetrahedra();
  std::vector<SampleId> owners;
  for (const auto& t : tets) {
    for (SampleId id : t.ids) owners.push_back(id);
  }
  std::sort(owners.begin(), owners.end());
  owners.erase(std::unique(owners.begin(), owners.end()), owners.end());
  std::vector<P3> pos;
  pos.reserve(pos.size() + owners.size());
  for (SampleId id : owners) pos.push_back(ToP(dt.position(id)));
  for (const auto& t : tets) {
    P3 v[4];
    for (int i = 0; i < 4; ++i) v[i] = ToP(dt.position(t.ids[static_cast<std::size_t>(i)]));
    if (CGAL::orientation(v[0], v[1], v[2], v[3]) != CGAL::POSITIVE) {
      return "a tetrahedron is not positively oriented";
    }
    for (std::size_t s = 0; s < pos.size(); ++s) {
      if (CGAL::side_of_oriented_sphere(v[0], v[1], v[2], v[3], pos[s]) == CGAL::ON_POSITIVE_SIDE) {
        return "sample " + std::to_string(owners[s]) + " lies inside a circumsphere";
      }
    }
  }
  return "";
}

std::string CheckEmptyCaps(const SphereDelaunay& dt) {
  const auto tris = dt.triangles();
  std::vector<P3> pos;
  std::vector<SampleId> owners;
  for (const auto& t : tris) {
    for (SampleId id : t.ids) owners.push_back(id);
  }
  std::sort(owners.begin(), owners.end());
  owners.erase(std::unique(owners.begin(), owners.end()), owners.end());
  pos.reserve(pos.size() + owners.size());
  for (SampleId id : owners) pos.push_back(ToP(dt.position(id)));
  const P3 o(0, 0, 0);
  for (const auto& t : tris) {
    const P3 a = ToP(dt.position(t.ids[0])), b = ToP(dt.position(t.ids[1])),
             c = ToP(dt.position(t.ids[2]));
    if (CGAL::orientation(o, a, b, c) != CGAL::POSITIVE) {
      return "a triangle is not positively oriented around the centre";
    }
    // The triangle's circumcircle bounds the cap on the far side of its plane from the centre.
    const auto centre_side = CGAL::orientation(a, b, c, o);
    for (std::size_t s = 0; s < pos.size(); ++s) {
      const auto side = CGAL::orientation(a, b, c, pos[s]);
      if (side != CGAL::COPLANAR && side != centre_side) {
        return "sample " + std::to_string(owners[s]) + " lies inside the circumcircle of (" +
               std::to_string(t.ids[0]) + ", " + std::to_string(t.ids[1]) + ", " +
               std::to_string(t.ids[2]) + ")";
      }
    }
  }
  return "";
}

Checker2::Checker2(const Delaunay2& dt) : dt_(dt) {
  std::vector<P2> pts, hull;
  for (const auto& t : dt.triangles()) {
    for (SampleId id : t.ids) pts.push_back(ToP(dt.position(id)));
  }
  CGAL::convex_hull_2(pts.begin(), pts.end(), std::back_inserter(hull));
  for (const auto& p : hull) hull_.emplace_back(p.x(), p.y());
}

std::string Checker2::check(const Vec2d& q, const Location& loc) const {
  if (auto w = CheckWeights(loc); !w.empty()) return w;
  const P2 qp = ToP(q);
  bool outside = false;
  double hull_dist = 1e300;
  for (std::size_t i = 0; i < hull_.size(); ++i) {
    const Vec2d& a = hull_[i];
    const Vec2d& b = hull_[(i + 1) % hull_.size()];
    if (CGAL::orientation(ToP(a), ToP(b), qp) == CGAL::NEGATIVE) outside = true;
    hull_dist = std::min(hull_dist, SegmentDistance(Vec3d(q.x(), q.y(), 0), Vec3d(a.x(), a.y(), 0),
                                                    Vec3d(b.x(), b.y(), 0)));
  }
  if (loc.kind == LocateKind::kOutsideHull) {
    if (!outside) return "query inside the hull reported outside: " + Ids(loc);
    if (!loc.clamped || loc.size != 2) return "outside query not clamped to an edge";
    if (std::abs(loc.clamp_distance - hull_dist) > 1e-9 * (1 + hull_dist)) {
      return "clamp distance " + std::to_string(loc.clamp_distance) + " but the hull is " +
             std::to_string(hull_dist) + " away";
    }
    const Vec2d p =
        loc.weights[0] * dt_.position(loc.ids[0]) + loc.weights[1] * dt_.position(loc.ids[1]);
    if (std::abs((p - q).norm() - hull_dist) > 1e-9 * (1 + hull_dist)) {
      return "clamped weights do not give the nearest hull point";
    }
    return "";
  }
  if (outside) return "query outside the hull reported " + Ids(loc);
  if (loc.size != 3) return "in-hull location without a triangle: " + Ids(loc);
  P2 v[3];
  Vec2d interp = Vec2d::Zero();
  for (int i = 0; i < 3; ++i) {
    v[i] = ToP(dt_.position(loc.ids[static_cast<std::size_t>(i)]));
    interp += loc.weights[static_cast<std::size_t>(i)] *
              dt_.position(loc.ids[static_cast<std::size_t>(i)]);
  }
  if (CGAL::orientation(v[0], v[1], v[2]) != CGAL::POSITIVE) return "located triangle is flat";
  int support = 0;
  for (int i = 0; i < 3; ++i) {
    const auto o = CGAL::orientation(v[(i + 1) % 3], v[(i + 2) % 3], qp);
    if (o == CGAL::NEGATIVE) return "located triangle does not contain the query: " + Ids(loc);
    const bool zero_w = loc.weights[static_cast<std::size_t>(i)] == 0.0;
    if ((o == CGAL::COLLINEAR) != zero_w) {
      return "weight " + std::to_string(i) +
             " is not zero exactly on the opposite edge: " + Ids(loc);
    }
    support += zero_w ? 0 : 1;
  }
  if (loc.kind != Expected(support, 3)) return "kind does not match the weights: " + Ids(loc);
  if ((interp - q).norm() > 1e-9 * (1 + q.norm())) return "weights do not reproduce the query";
  return "";
}

Checker3::Checker3(const Delaunay3& dt) : dt_(dt), tets_(dt.tetrahedra()) {
  for (const auto& t : tets_) {
    for (int i = 0; i < 4; ++i) {
      if (t.neighbours[static_cast<std::size_t>(i)] != -1) continue;
      std::array<Vec3d, 3> f;
      int k = 0;
      for (int j = 0; j < 4; ++j) {
        if (j != i)
          f[static_cast<std::size_t>(k++)] = dt.position(t.ids[static_cast<std::size_t>(j)]);
      }
      hull_.push_back(f);
    }
  }
}

std::string Checker3::check(const Vec3d& q, const Location& loc) const {
  if (auto w = CheckWeights(loc); !w.empty()) return w;
  const P3 qp = ToP(q);
  if (loc.kind == LocateKind::kOutsideHull) {
    for (const auto& t : tets_) {
      P3 v[4];
      for (int i = 0; i < 4; ++i) v[i] = ToP(dt_.position(t.ids[static_cast<std::size_t>(i)]));
      bool in = true;
      for (int i = 0; i < 4 && in; ++i) {
        P3 s[4] = {v[0], v[1], v[2], v[3]};
        s[i] = qp;
        in = CGAL::orientation(s[0], s[1], s[2], s[3]) != CGAL::NEGATIVE;
      }
      if (in) return "query inside a tetrahedron reported outside";
    }
    double best = 1e300;
    for (const auto& f : hull_) best = std::min(best, TriangleDistance(q, f[0], f[1], f[2]));
    if (!loc.clamped || loc.size != 3) return "outside query not clamped to a hull face";
    if (std::abs(loc.clamp_distance - best) > 1e-9 * (1 + best)) {
      return "clamp distance " + std::to_string(loc.clamp_distance) + " but the hull is " +
             std::to_string(best) + " away";
    }
    return "";
  }
  if (loc.size != 4) return "in-hull location without a tetrahedron: " + Ids(loc);
  P3 v[4];
  Vec3d interp = Vec3d::Zero();
  for (int i = 0; i < 4; ++i) {
    const Vec3d p = dt_.position(loc.ids[static_cast<std::size_t>(i)]);
    v[i] = ToP(p);
    interp += loc.weights[static_cast<std::size_t>(i)] * p;
  }
  if (CGAL::orientation(v[0], v[1], v[2], v[3]) != CGAL::POSITIVE) return "flat tetrahedron";
  int support = 0;
  for (int i = 0; i < 4; ++i) {
    P3 s[4] = {v[0], v[1], v[2], v[3]};
    s[i] = qp;
    const auto o = CGAL::orientation(s[0], s[1], s[2], s[3]);
    if (o == CGAL::NEGATIVE) return "located tetrahedron does not contain the query: " + Ids(loc);
    const bool zero_w = loc.weights[static_cast<std::size_t>(i)] == 0.0;
    if ((o == CGAL::COPLANAR) != zero_w) return "zero weight off the opposite face: " + Ids(loc);
    support += zero_w ? 0 : 1;
  }
  if (loc.kind != Expected(support, 4)) return "kind does not match the weights: " + Ids(loc);
  if ((interp - q).norm() > 1e-9 * (1 + q.norm())) return "weights do not reproduce the query";
  return "";
}

CheckerSphere::CheckerSphere(const SphereDelaunay& dt) : dt_(dt), tris_(dt.triangles()) {
  for (const auto& t : tris_) {
    for (int i = 0; i < 3; ++i) {
      if (t.neighbours[static_cast<std::size_t>(i)] != -1) continue;
      boundary_.push_back({dt.position(t.ids[static_cast<std::size_t>((i + 1) % 3)]),
                           dt.position(t.ids[static_cast<std::size_t>((i + 2) % 3)])});
    }
  }
}

std::string CheckerSphere::check(const Vec3d& q, const Location& loc) const {
  if (auto w = CheckWeights(loc); !w.empty()) return w;
  const P3 o(0, 0, 0), qp = ToP(q);
  auto contains = [&](const Triangle& t) {
    for (int i = 0; i < 3; ++i) {
      const P3 a = ToP(dt_.position(t.ids[static_cast<std::size_t>((i + 1) % 3)]));
      const P3 b = ToP(dt_.position(t.ids[static_cast<std::size_t>((i + 2) % 3)]));
      if (CGAL::orientation(o, a, b, qp) == CGAL::NEGATIVE) return false;
    }
    return true;
  };
  if (loc.kind == LocateKind::kOutsideHull) {
    for (const auto& t : tris_) {
      if (contains(t)) return "direction inside a triangle reported outside";
    }
    // Angle to the nearest boundary arc, by dense sampling of each arc (independent of the
    // closed form the implementation uses).
    double best = 1e300;
    const Vec3d qn = q.normalized();
    for (const auto& arc : boundary_) {
      for (int s = 0; s <= 2000; ++s) {
        const Vec3d x = (arc[0] * (2000 - s) + arc[1] * s).normalized();
        best = std::min(best, std::acos(std::clamp(qn.dot(x), -1.0, 1.0)));
      }
    }
    if (!loc.clamped || loc.size != 2) return "outside direction not clamped to an arc";
    if (!(loc.clamp_distance <= best + 1e-9) || loc.clamp_distance < best - 1e-3) {
      return "clamp angle " + std::to_string(loc.clamp_distance) + " but the boundary is " +
             std::to_string(best) + " away";
    }
    return "";
  }
  if (loc.size != 3) return "in-hull location without a triangle: " + Ids(loc);
  Triangle t;
  for (int i = 0; i < 3; ++i)
    t.ids[static_cast<std::size_t>(i)] = loc.ids[static_cast<std::size_t>(i)];
  if (!contains(t)) return "located triangle does not contain the direction: " + Ids(loc);
  int support = 0;
  Vec3d interp = Vec3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const P3 a = ToP(dt_.position(t.ids[static_cast<std::size_t>((i + 1) % 3)]));
    const P3 b = ToP(dt_.position(t.ids[static_cast<std::size_t>((i + 2) % 3)]));
    const bool zero_w = loc.weights[static_cast<std::size_t>(i)] == 0.0;
    if ((CGAL::orientation(o, a, b, qp) == CGAL::COPLANAR) != zero_w) {
      return "zero weight off the opposite arc: " + Ids(loc);
    }
    support += zero_w ? 0 : 1;
    interp +=
        loc.weights[static_cast<std::size_t>(i)] * dt_.position(t.ids[static_cast<std::size_t>(i)]);
  }
  if (loc.kind != Expected(support, 3)) return "kind does not match the weights: " + Ids(loc);
  // Gnomonic weights: the interpolated point lies on the ray of q.
  if (interp.normalized().cross(q.normalized()).norm() > 1e-9) return "weights miss the ray";
  return "";
}

}  // namespace soi::nav::testing
