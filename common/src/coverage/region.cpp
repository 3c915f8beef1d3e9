// Region queries without CGAL: containment, clearance and shortest paths. The visibility graph
// is written here because CGAL's visibility packages answer "what does a point see", not
// "shortest path between two points", and the graph over reflex vertices with a uniform edge
// grid is small enough for indoor floor plans (bounding-box rejects keep each test cheap).
#include "soi/common/coverage/region.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace soi::coverage {
namespace {

constexpr double kEps = 1e-9;  // metres: points this close to a line are on it

double Cross(const Vec2d& a, const Vec2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Signed distance of p from the line through a and b (positive: left of a->b).
double SideOf(const Vec2d& a, const Vec2d& b, const Vec2d& p) {
  const double len = (b - a).norm();
  if (len <= 0) return 0;
  return Cross(b - a, p - a) / len;
}

int Sign(double v) {
  return v > kEps ? 1 : (v < -kEps ? -1 : 0);
}

Vec2d ClosestOnSegment(const Vec2d& p, const Vec2d& a, const Vec2d& b) {
  const Vec2d d = b - a;
  const double l2 = d.squaredNorm();
  if (l2 <= 0) return a;
  const double t = std::clamp((p - a).dot(d) / l2, 0.0, 1.0);
  return a + t * d;
}

}  // namespace

WalkableRegion::WalkableRegion(std::vector<RegionPolygon> polygons)
    : polygons_(std::move(polygons)) {
  for (RegionPolygon& rp : polygons_) {
    if (scene::SignedArea(rp.outer) < 0) std::reverse(rp.outer.begin(), rp.outer.end());
    for (Polygon2& h : rp.holes) {
      if (scene::SignedArea(h) > 0) std::reverse(h.begin(), h.end());
    }
  }
  auto add_ring = [&](const Polygon2& ring) {
    for (std::size_t i = 0; i < ring.size(); ++i) {
      edges_.push_back({ring[i], ring[(i + 1) % ring.size()]});
    }
  };
  for (const RegionPolygon& rp : polygons_) {
    add_ring(rp.outer);
    for (const Polygon2& h : rp.holes) add_ring(h);
  }
  BuildVisibilityGraph();
}

double WalkableRegion::Area() const {
  double a = 0;
  for (const RegionPolygon& rp : polygons_) {
    a += std::abs(scene::SignedArea(rp.outer));
    for (const Polygon2& h : rp.holes) a -= std::abs(scene::SignedArea(h));
  }
  return a;
}

Eigen::AlignedBox2d WalkableRegion::Bounds() const {
  Eigen::AlignedBox2d box;
  for (const RegionPolygon& rp : polygons_) {
    for (const Vec2d& p : rp.outer) box.extend(p);
  }
  return box;
}

int WalkableRegion::PolygonAt(const Vec2d& p) const {
  for (std::size_t i = 0; i < polygons_.size(); ++i) {
    const RegionPolygon& rp = polygons_[i];
    if (scene::Locate(rp.outer, p) == scene::Where::kOutside) continue;
    bool in_hole = false;
    for (const Polygon2& h : rp.holes) {
      if (scene::Locate(h, p) == scene::Where::kInside) {
        in_hole = true;
        break;
      }
    }
    if (!in_hole) return static_cast<int>(i);
  }
  return -1;
}

double WalkableRegion::DistanceToBoundary(const Vec2d& p) const {
  double best = std::numeric_limits<double>::infinity();
  for (const scene::Segment& e : edges_) best = std::min(best, scene::DistanceToSegment(p, e));
  return best;
}

bool WalkableRegion::SegmentInside(const Vec2d& a, const Vec2d& b) const {
  if ((b - a).norm() <= kEps) return Contains(a);
  std::vector<double> cuts{0.0, 1.0};
  const Vec2d d = b - a;
  const double l2 = d.squaredNorm();
  for (const scene::Segment& e : edges_) {
    // Quick reject on bounding boxes.
    if (std::max(e.a.x(), e.b.x()) < std::min(a.x(), b.x()) - kEps ||
        std::min(e.a.x(), e.b.x()) > std::max(a.x(), b.x()) + kEps ||
        std::max(e.a.y(), e.b.y()) < std::min(a.y(), b.y()) - kEps ||
        std::min(e.a.y(), e.b.y()) > std::max(a.y(), b.y()) + kEps) {
      continue;
    }
    const int o1 = Sign(SideOf(a, b, e.a)), o2 = Sign(SideOf(a, b, e.b));
    const int o3 = Sign(SideOf(e.a, e.b, a)), o4 = Sign(SideOf(e.a, e.b, b));
    if (o1 * o2 < 0 && o3 * o4 < 0) return false;  // proper crossing
    for (const Vec2d& v : {e.a, e.b}) {
      if (scene::DistanceToSegment(v, {a, b}) <= kEps) cuts.push_back((v - a).dot(d) / l2);
    }
    // The segment touches the edge's interior at a or b: the piece next to it is tested below.
  }
  std::sort(cuts.begin(), cuts.end());
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    if (cuts[i + 1] - cuts[i] <= 1e-12) continue;
    if (!Contains(a + 0.5 * (cuts[i] + cuts[i + 1]) * d)) return false;
  }
  return Contains(a) && Contains(b);
}

Vec2d WalkableRegion::ClosestInside(const Vec2d& p) const {
  if (Contains(p) || edges_.empty()) return p;
  Vec2d best = p;
  double best_d = std::numeric_limits<double>::infinity();
  for (const scene::Segment& e : edges_) {
    const Vec2d q = ClosestOnSegment(p, e.a, e.b);
    const double dq = (q - p).norm();
    if (dq < best_d) {
      best_d = dq;
      best = q;
    }
  }
  return best;
}

void WalkableRegion::BuildVisibilityGraph() {
  // Reflex vertices (the region turns right there: outer CCW, holes CW, region on the left),
  // with their ring neighbours for the tangency test.
  struct Node {
    Vec2d p, prev, next;
  };
  std::vector<Node> nodes;
  auto scan = [&](const Polygon2& ring) {
    const std::size_t n = ring.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2d& pv = ring[(i + n - 1) % n];
      const Vec2d& v = ring[i];
      const Vec2d& nx = ring[(i + 1) % n];
      if (Cross(v - pv, nx - v) < -1e-12) nodes.push_back({v, pv, nx});
    }
  };
  for (const RegionPolygon& rp : polygons_) {
    scan(rp.outer);
    for (const Polygon2& h : rp.holes) scan(h);
  }
  // A shortest path only bends at a reflex vertex where it is tangent to the boundary: both ring
  // neighbours lie on one side of the line through it.
  auto tangent = [](const Node& u, const Vec2d& other) {
    const int s1 = Sign(SideOf(u.p, other, u.prev)), s2 = Sign(SideOf(u.p, other, u.next));
    return s1 * s2 >= 0;
  };
  nodes_.clear();
  for (const Node& n : nodes) nodes_.push_back(n.p);
  adjacency_.assign(nodes.size(), {});
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    for (std::size_t j = i + 1; j < nodes.size(); ++j) {
      if (!tangent(nodes[i], nodes[j].p) || !tangent(nodes[j], nodes[i].p)) continue;
      if (!SegmentInside(nodes[i].p, nodes[j].p)) continue;
      const double w = (nodes[i].p - nodes[j].p).norm();
      adjacency_[i].emplace_back(static_cast<int>(j), w);
      adjacency_[j].emplace_back(static_cast<int>(i), w);
    }
  }
}

Result<std::vector<Vec2d>> WalkableRegion::ShortestPath(const Vec2d& a, const Vec2d& b) const {
  if (!Contains(a)) {
    return InvalidArgument("path start (" + std::to_string(a.x()) + ", " + std::to_string(a.y()) +
                           ") is outside the walkable region");
  }
  if (!Contains(b)) {
    return InvalidArgument("path goal (" + std::to_string(b.x()) + ", " + std::to_string(b.y()) +
                           ") is outside the walkable region");
  }
  if (SegmentInside(a, b)) return std::vector<Vec2d>{a, b};
  const int n = static_cast<int>(nodes_.size());
  const int src = n, dst = n + 1;
  std::vector<std::vector<std::pair<int, double>>> extra(2);
  std::vector<bool> sees_goal(n, false);
  for (int i = 0; i < n; ++i) {
    if (SegmentInside(a, nodes_[i])) extra[0].emplace_back(i, (a - nodes_[i]).norm());
    if (SegmentInside(nodes_[i], b)) sees_goal[i] = true;
  }
  std::vector<double> dist(n + 2, std::numeric_limits<double>::infinity());
  std::vector<int> from(n + 2, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  dist[src] = 0;
  queue.emplace(0, src);
  while (!queue.empty()) {
    // Plain variables: clang 14 cannot capture structured bindings in the lambda below.
    const double du = queue.top().first;
    const int u = queue.top().second;
    queue.pop();
    if (du > dist[u]) continue;
    if (u == dst) break;
    auto relax = [&](int v, double w) {
      if (du + w < dist[v]) {
        dist[v] = du + w;
        from[v] = u;
        queue.emplace(dist[v], v);
      }
    };
    if (u == src) {
      for (const auto& [v, w] : extra[0]) relax(v, w);
      continue;
    }
    for (const auto& [v, w] : adjacency_[u]) relax(v, w);
    if (sees_goal[u]) relax(dst, (nodes_[u] - b).norm());
  }
  if (from[dst] < 0) {
    return NotFound("no path inside the walkable region from (" + std::to_string(a.x()) + ", " +
                    std::to_string(a.y()) + ") to (" + std::to_string(b.x()) + ", " +
                    std::to_string(b.y()) + "): they lie in separate pieces");
  }
  std::vector<Vec2d> path;
  for (int v = dst; v >= 0; v = from[v]) {
    path.push_back(v == dst ? b : (v == src ? a : nodes_[v]));
    if (v == src) break;
  }
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace soi::coverage
