#include "soi/host/sea/tree.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <stdexcept>
#include <tuple>

#include "soi/common/navspace/delaunay2.hpp"

namespace soi::sea {

const char* NodeKindName(NodeKind kind) {
  switch (kind) {
    case NodeKind::kReference: return "reference";
    case NodeKind::kResidual: return "residual";
    case NodeKind::kPlaceholder: return "placeholder";
  }
  return "unknown";
}

Status TreeOptions::Validate() const {
  if (levels_per_reference < 1 || levels_per_reference > 1000) {
    return InvalidArgument("levels_per_reference must be 1..1000, got " +
                           std::to_string(levels_per_reference));
  }
  if (priority == CollapsePriority::kResidualEnergy && !energy)
    return InvalidArgument("priority residual energy needs an energy function");
  return Status::Ok();
}

namespace {

struct Builder {
  const std::vector<geom::Vec2d>& vp;
  Tree tree;
  std::vector<std::int32_t> current;  // per image vertex: the node standing for it now
  std::vector<std::size_t> images_below;

  explicit Builder(const std::vector<geom::Vec2d>& v) : vp(v) {
    tree.nodes.reserve(2 * v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      TreeNode n;
      n.image = static_cast<std::uint32_t>(i);
      n.position = v[i];
      tree.nodes.push_back(n);
      current.push_back(static_cast<std::int32_t>(i));
      images_below.push_back(1);
    }
  }

  // The parent goes to `keep`'s viewpoint, so no resampled image enters the tree.
  void Merge(std::uint64_t keep, std::uint64_t remove) {
    TreeNode p;
    p.image = static_cast<std::uint32_t>(keep);
    p.position = vp[keep];
    p.children = {current[remove], current[keep]};
    const auto id = static_cast<std::int32_t>(tree.nodes.size());
    tree.nodes[static_cast<std::size_t>(current[remove])].parent = id;
    tree.nodes[static_cast<std::size_t>(current[keep])].parent = id;
    tree.nodes.push_back(p);
    current[keep] = id;
    images_below[keep] += images_below[remove];
    ++tree.collapses;
  }
};

}  // namespace

Result<Tree> BuildTree(const std::vector<geom::Vec2d>& viewpoints, const TreeOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate().WithContext("tree options"));
  if (viewpoints.empty()) return InvalidArgument("tree: no viewpoints");
  if (viewpoints.size() > (std::size_t{1} << 30))
    return InvalidArgument("tree: more than 2^30 viewpoints");
  for (std::size_t i = 0; i < viewpoints.size(); ++i) {
    if (!viewpoints[i].allFinite())
      return InvalidArgument("tree: viewpoint " + std::to_string(i) + " is not finite");
  }

  Builder b(viewpoints);
  nav::Delaunay2 dt;
  std::vector<nav::Sample2> samples(viewpoints.size());
  for (std::size_t i = 0; i < viewpoints.size(); ++i) samples[i] = {i, viewpoints[i]};
  // Captures at one position collapse first (distance 0), into the vertex that owns it, in rounds
  // of pairs: a cart standing still for n frames gives a subtree of depth log2(n), not a chain.
  std::map<std::uint64_t, std::vector<std::uint64_t>> at_vertex;
  for (const nav::DuplicateMerge& m : dt.insert(samples)) at_vertex[m.vertex].push_back(m.alias);
  for (auto& [vertex, aliases] : at_vertex) {
    std::vector<std::uint64_t> round{vertex};
    round.insert(round.end(), aliases.begin(), aliases.end());
    while (round.size() > 1) {
      std::vector<std::uint64_t> next;
      for (std::size_t k = 0; k + 1 < round.size(); k += 2) {
        b.Merge(round[k], round[k + 1]);
        next.push_back(round[k]);
      }
      if (round.size() % 2 == 1) next.push_back(round.back());
      round.swap(next);
    }
  }

  using Entry = std::tuple<double, std::uint64_t, std::uint64_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap;
  auto push = [&](std::uint64_t a, std::uint64_t c) {
    if (a > c) std::swap(a, c);
    const double key =
        options.priority == CollapsePriority::kInverseDistance
            ? (viewpoints[a] - viewpoints[c]).norm()
            : options.energy(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(c));
    heap.emplace(key, a, c);
  };
  for (const nav::Edge& e : dt.edges()) push(e.a, e.b);

  // Lazy heap: an entry whose endpoints are gone or no longer neighbours is skipped; a collapse
  // pushes the edges around its hole (the local retriangulation's new edges among them).
  while (!heap.empty()) {
    const auto [key, a, c] = heap.top();
    heap.pop();
    if (!dt.contains(a) || !dt.contains(c) || dt.vertexOf(a) != a || dt.vertexOf(c) != c) continue;
    const std::vector<nav::SampleId> na = dt.neighbours(a);
    if (!std::binary_search(na.begin(), na.end(), c)) continue;
    // Keep the viewpoint with more images below it: the parent stays nearer the cluster's
    // middle and the tree stays shallower.
    const bool keep_a =
        b.images_below[a] > b.images_below[c] || (b.images_below[a] == b.images_below[c] && a < c);
    const std::uint64_t keep = keep_a ? a : c, remove = keep_a ? c : a;
    const std::vector<nav::SampleId> around = dt.neighbours(remove);
    dt.collapse(remove, keep);
    b.Merge(keep, remove);
    for (nav::SampleId w : around) {
      if (!dt.contains(w)) continue;
      for (nav::SampleId x : dt.neighbours(w)) push(w, x);
    }
  }
  // A triangulation stays connected, so this only guards the degenerate spaces' edge cases.
  while (dt.vertexCount() > 1) {
    const std::vector<nav::Edge> edges = dt.edges();
    if (edges.empty()) return Internal("tree: vertices left without edges");
    const nav::Edge e = edges.front();
    dt.collapse(e.b, e.a);
    b.Merge(e.a, e.b);
  }

  Tree& t = b.tree;
  t.root = static_cast<std::int32_t>(t.nodes.size() - 1);
  // Parents come after their children, so one backward pass sets levels and image owners.
  for (std::size_t k = t.nodes.size(); k-- > 0;) {
    TreeNode& n = t.nodes[k];
    if (n.parent == kNoNode) {
      n.level = 0;
      n.image_node = static_cast<std::int32_t>(k);
    } else {
      const TreeNode& p = t.nodes[static_cast<std::size_t>(n.parent)];
      if (p.level + 1 > 65535) return Internal("tree: deeper than 65535 levels");
      n.level = static_cast<std::uint16_t>(p.level + 1);
      n.image_node = p.image == n.image ? p.image_node : static_cast<std::int32_t>(k);
    }
    n.kind = n.image_node == static_cast<std::int32_t>(k) ? NodeKind::kReference
                                                          : NodeKind::kPlaceholder;
    t.depth = std::max(t.depth, static_cast<int>(n.level));
  }
  t.image_owner.assign(viewpoints.size(), kNoNode);
  const int L = options.levels_per_reference;
  std::vector<char> is_source(t.nodes.size(), 0);
  for (std::size_t k = t.nodes.size(); k-- > 0;) {
    TreeNode& n = t.nodes[k];
    if (n.kind == NodeKind::kPlaceholder) continue;
    t.image_owner[n.image] = static_cast<std::int32_t>(k);
    if (n.level % L == 0) continue;
    std::int32_t a = n.parent;
    while (t.nodes[static_cast<std::size_t>(a)].level % L != 0)
      a = t.nodes[static_cast<std::size_t>(a)].parent;
    const std::int32_t src = t.nodes[static_cast<std::size_t>(a)].image_node;
    n.kind = NodeKind::kResidual;
    n.image_node = src;
    is_source[static_cast<std::size_t>(src)] = 1;
  }
  for (std::size_t k = 0; k < t.nodes.size(); ++k) {
    if (is_source[k]) {
      t.nodes[k].kind = NodeKind::kReference;
      t.nodes[k].image_node = static_cast<std::int32_t>(k);
    }
  }
  for (TreeNode& n : t.nodes) {
    if (n.leaf()) {
      n.bounds = {n.position.x(), n.position.y(), n.position.x(), n.position.y()};
      continue;
    }
    n.bounds = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (std::int32_t c : n.children) {
      if (c == kNoNode) continue;
      const auto& cb = t.nodes[static_cast<std::size_t>(c)].bounds;
      n.bounds = {std::min(n.bounds[0], cb[0]), std::min(n.bounds[1], cb[1]),
                  std::max(n.bounds[2], cb[2]), std::max(n.bounds[3], cb[3])};
    }
  }
  return std::move(b.tree);
}

std::string CheckTree(const Tree& t, int L) {
  const auto n = static_cast<std::int32_t>(t.nodes.size());
  auto name = [](std::int32_t k) { return "node " + std::to_string(k); };
  if (n == 0) return "no nodes";
  if (t.root < 0 || t.root >= n) return "root " + std::to_string(t.root) + " out of range";
  std::vector<int> stored(t.image_owner.size(), 0);
  for (std::int32_t k = 0; k < n; ++k) {
    const TreeNode& x = t.nodes[static_cast<std::size_t>(k)];
    if ((x.parent == kNoNode) != (k == t.root)) return name(k) + ": parent link vs root";
    if (x.image >= t.image_owner.size()) return name(k) + ": image out of range";
    if (x.parent != kNoNode) {
      if (x.parent < 0 || x.parent >= n) return name(k) + ": parent out of range";
      const TreeNode& p = t.nodes[static_cast<std::size_t>(x.parent)];
      if (p.children[0] != k && p.children[1] != k) return name(k) + ": parent lacks it";
      if (x.level != p.level + 1) return name(k) + ": level is not parent's + 1";
    } else if (x.level != 0) {
      return name(k) + ": root level is not 0";
    }
    for (std::int32_t c : x.children) {
      if (c == kNoNode) continue;
      if (c < 0 || c >= n || t.nodes[static_cast<std::size_t>(c)].parent != k)
        return name(k) + ": child link broken";
      const auto& cb = t.nodes[static_cast<std::size_t>(c)].bounds;
      if (cb[0] < x.bounds[0] || cb[1] < x.bounds[1] || cb[2] > x.bounds[2] || cb[3] > x.bounds[3])
        return name(k) + ": bounds do not hold child " + std::to_string(c);
    }
    if (x.position.x() < x.bounds[0] || x.position.x() > x.bounds[2] ||
        x.position.y() < x.bounds[1] || x.position.y() > x.bounds[3])
      return name(k) + ": bounds do not hold its viewpoint";
    if (x.image_node < 0 || x.image_node >= n) return name(k) + ": image_node out of range";
    const TreeNode& in = t.nodes[static_cast<std::size_t>(x.image_node)];
    switch (x.kind) {
      case NodeKind::kPlaceholder: {
        if (in.kind == NodeKind::kPlaceholder || in.image != x.image)
          return name(k) + ": placeholder does not point at a stored node of its image";
        std::int32_t a = x.parent;
        while (a != kNoNode && a != x.image_node) a = t.nodes[static_cast<std::size_t>(a)].parent;
        if (a == kNoNode) return name(k) + ": placeholder points at a non-ancestor";
        break;
      }
      case NodeKind::kReference:
        if (x.image_node != k) return name(k) + ": reference does not point at itself";
        ++stored[x.image];
        break;
      case NodeKind::kResidual: {
        if (in.kind != NodeKind::kReference) return name(k) + ": residual source not a reference";
        if (x.level % L == 0) return name(k) + ": residual on a reference level";
        std::int32_t a = x.parent;
        while (a != kNoNode && t.nodes[static_cast<std::size_t>(a)].level % L != 0)
          a = t.nodes[static_cast<std::size_t>(a)].parent;
        if (a == kNoNode || t.nodes[static_cast<std::size_t>(a)].image_node != x.image_node)
          return name(k) + ": residual not predicted from its L-level subtree root";
        ++stored[x.image];
        break;
      }
    }
    if (x.kind != NodeKind::kPlaceholder && x.parent != kNoNode &&
        t.nodes[static_cast<std::size_t>(x.parent)].image == x.image)
      return name(k) + ": stored below a node of the same image";
  }
  for (std::size_t i = 0; i < stored.size(); ++i) {
    if (stored[i] != 1)
      return "image " + std::to_string(i) + " stored " + std::to_string(stored[i]) + " times";
  }
  return {};
}

}  // namespace soi::sea
