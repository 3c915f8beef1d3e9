#include "soi/common/scene/floor.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace soi::scene {
namespace {

double Cross(const Vec2d& u, const Vec2d& v) {
  return u.x() * v.y() - u.y() * v.x();
}

// Side of c relative to the directed line a->b: +1 left, -1 right, 0 within eps of the line.
int Side(const Vec2d& a, const Vec2d& b, const Vec2d& c, double eps) {
  const Vec2d d = b - a;
  const double len = d.norm();
  const double cr = Cross(d, c - a);
  if (len == 0.0) return (c - a).norm() <= eps ? 0 : 1;
  if (std::abs(cr) <= eps * len) return 0;
  return cr > 0 ? 1 : -1;
}

bool OnSegment(const Vec2d& p, const Segment& s, double eps) {
  return DistanceToSegment(p, s) <= eps;
}

// Whether closed segments s and t share a point (to eps).
bool SegmentsTouch(const Segment& s, const Segment& t, double eps) {
  const int o1 = Side(s.a, s.b, t.a, eps), o2 = Side(s.a, s.b, t.b, eps);
  const int o3 = Side(t.a, t.b, s.a, eps), o4 = Side(t.a, t.b, s.b, eps);
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;
  return OnSegment(t.a, s, eps) || OnSegment(t.b, s, eps) || OnSegment(s.a, t, eps) ||
         OnSegment(s.b, t, eps);
}

}  // namespace

double SignedArea(const Polygon2& poly) {
  double a = 0;
  for (std::size_t i = 0, n = poly.size(); i < n; ++i) a += Cross(poly[i], poly[(i + 1) % n]);
  return 0.5 * a;
}

double DistanceToSegment(const Vec2d& p, const Segment& s) {
  const Vec2d d = s.b - s.a;
  const double l2 = d.squaredNorm();
  if (l2 == 0.0) return (p - s.a).norm();
  const double t = std::clamp((p - s.a).dot(d) / l2, 0.0, 1.0);
  return (p - (s.a + t * d)).norm();
}

double DistanceToBoundary(const Polygon2& poly, const Vec2d& p) {
  double best = INFINITY;
  for (std::size_t i = 0, n = poly.size(); i < n; ++i) {
    best = std::min(best, DistanceToSegment(p, {poly[i], poly[(i + 1) % n]}));
  }
  return best;
}

Where Locate(const Polygon2& poly, const Vec2d& p, double eps) {
  const std::size_t n = poly.size();
  if (n < 3) return Where::kOutside;
  if (DistanceToBoundary(poly, p) <= eps) return Where::kBoundary;
  // Crossing number with the half-open rule (a vertex exactly at p.y counts for one edge only).
  bool inside = false;
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2d& u = poly[i];
    const Vec2d& v = poly[j];
    if ((u.y() > p.y()) != (v.y() > p.y())) {
      const double x = u.x() + (p.y() - u.y()) * (v.x() - u.x()) / (v.y() - u.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside ? Where::kInside : Where::kOutside;
}

bool IsSimplePolygon(const Polygon2& poly, std::string* why, double eps) {
  auto fail = [&](std::string msg) {
    if (why) *why = std::move(msg);
    return false;
  };
  const std::size_t n = poly.size();
  if (n < 3) return fail(fmt::format("a polygon needs at least 3 vertices, got {}", n));
  for (std::size_t i = 0; i < n; ++i) {
    if (!poly[i].allFinite()) return fail(fmt::format("vertex {} is not finite", i));
    for (std::size_t j = i + 1; j < n; ++j) {
      if ((poly[i] - poly[j]).norm() <= eps) {
        return fail(fmt::format("vertices {} and {} coincide", i, j));
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Segment e{poly[i], poly[(i + 1) % n]};
    for (std::size_t j = i + 1; j < n; ++j) {
      const Segment f{poly[j], poly[(j + 1) % n]};
      const bool neighbours = j == i + 1 || (i == 0 && j == n - 1);
      if (neighbours) {
        // Neighbours share one vertex; they must not fold back onto each other.
        const Vec2d shared = j == i + 1 ? e.b : e.a;
        const Vec2d other_e = j == i + 1 ? e.a : e.b;
        const Vec2d other_f = j == i + 1 ? f.b : f.a;
        if (Side(other_e, shared, other_f, eps) == 0 &&
            (other_e - shared).dot(other_f - shared) > 0) {
          return fail(fmt::format("edges {} and {} fold back onto each other", i, j));
        }
        continue;
      }
      if (SegmentsTouch(e, f, eps)) return fail(fmt::format("edges {} and {} cross", i, j));
    }
  }
  if (std::abs(SignedArea(poly)) <= eps) return fail("the polygon has zero area");
  return true;
}

bool SightLineClear(const Vec2d& a, const Vec2d& b, std::span<const Segment> walls, double eps) {
  const Vec2d d = b - a;
  const double len = d.norm();
  if (len <= eps) return true;
  const double teps = eps / len;  // eps as a fraction of the sight line
  // Contacts of the sight line with wall ends (t, side of the wall's other end) and runs of
  // walls lying along it [t0, t1]; both are judged together below.
  struct Contact {
    double t0, t1;
    int side;  // +1 / -1: the wall leaves the line to that side; 0: the wall lies along it
  };
  std::vector<Contact> contacts;
  auto param = [&](const Vec2d& p) { return (p - a).dot(d) / (len * len); };
  for (const Segment& w : walls) {
    const int sp = Side(a, b, w.a, eps), sq = Side(a, b, w.b, eps);
    if (sp != 0 && sq != 0) {
      if (sp == sq) continue;
      const int sa = Side(w.a, w.b, a, eps), sb = Side(w.a, w.b, b, eps);
      if (sa == 0 || sb == 0) continue;  // a or b on this wall: its own wall does not block
      if (sa != sb) return false;        // proper crossing
      continue;
    }
    if (sp == 0 && sq == 0) {
      double t0 = param(w.a), t1 = param(w.b);
      if (t0 > t1) std::swap(t0, t1);
      if (t1 < -teps || t0 > 1 + teps) continue;
      contacts.push_back({std::max(t0, 0.0), std::min(t1, 1.0), 0});
      continue;
    }
    // Exactly one end on the line.
    const Vec2d& on = sp == 0 ? w.a : w.b;
    const double t = param(on);
    if (t < -teps || t > 1 + teps) continue;
    contacts.push_back({t, t, sp == 0 ? sq : sp});
  }
  if (contacts.empty()) return true;
  std::sort(contacts.begin(), contacts.end(),
            [](const Contact& x, const Contact& y) { return x.t0 < y.t0; });
  // Group contacts joined along the line (a corner, or walls running along it), then a group
  // blocks when walls leave it to both sides, unless the group reaches a or b.
  std::size_t i = 0;
  while (i < contacts.size()) {
    double end = contacts[i].t1;
    const double start = contacts[i].t0;
    bool left = false, right = false;
    std::size_t j = i;
    while (j < contacts.size() && contacts[j].t0 <= end + teps) {
      end = std::max(end, contacts[j].t1);
      left |= contacts[j].side > 0;
      right |= contacts[j].side < 0;
      ++j;
    }
    const bool at_endpoint = start <= teps || end >= 1 - teps;
    if (left && right && !at_endpoint) return false;
    i = j;
  }
  return true;
}

Polygon2 ConvexHull(std::vector<Vec2d> p) {
  std::sort(p.begin(), p.end(), [](const Vec2d& u, const Vec2d& v) {
    return u.x() < v.x() || (u.x() == v.x() && u.y() < v.y());
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  // Andrew's monotone chain.
  Polygon2 h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && Cross(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  return h;
}

std::vector<std::array<int, 3>> TriangulatePolygon(const Polygon2& poly) {
  std::vector<std::array<int, 3>> out;
  if (!IsSimplePolygon(poly, nullptr)) return out;
  std::vector<int> idx(poly.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  if (SignedArea(poly) < 0) std::reverse(idx.begin(), idx.end());
  auto at = [&](int i) -> const Vec2d& { return poly[static_cast<std::size_t>(i)]; };
  std::size_t guard = 0;
  while (idx.size() > 3 && guard++ < 4 * poly.size() * poly.size()) {
    bool clipped = false;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const int i0 = idx[(k + idx.size() - 1) % idx.size()], i1 = idx[k],
                i2 = idx[(k + 1) % idx.size()];
      const double turn = Cross(at(i1) - at(i0), at(i2) - at(i0));
      if (std::abs(turn) <= kFloorEps * (at(i2) - at(i0)).norm()) {
        // A vertex on a straight run adds no triangle; drop it.
        idx.erase(idx.begin() + static_cast<std::ptrdiff_t>(k));
        clipped = true;
        break;
      }
      if (turn < 0) continue;  // reflex
      bool contains = false;
      for (int m : idx) {
        if (m == i0 || m == i1 || m == i2) continue;
        const Polygon2 tri{at(i0), at(i1), at(i2)};
        if (Locate(tri, at(m)) != Where::kOutside) {
          contains = true;
          break;
        }
      }
      if (contains) continue;
      out.push_back({i0, i1, i2});
      idx.erase(idx.begin() + static_cast<std::ptrdiff_t>(k));
      clipped = true;
      break;
    }
    if (!clipped) break;
  }
  if (idx.size() == 3) out.push_back({idx[0], idx[1], idx[2]});
  return out;
}

}  // namespace soi::scene
