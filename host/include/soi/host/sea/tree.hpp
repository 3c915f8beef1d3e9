// The multiresolution tree of a sea of images (vis2002 section 5, cga2003 "Image hierarchy and
// compression"): a binary tree built bottom up by half-edge collapses of the Delaunay
// triangulation of the capture viewpoints. Each collapse of an edge (u, v) removes u and puts a
// new parent at v's viewpoint over the nodes that stood for u and v; the child at v's viewpoint
// then holds no image of its own (a placeholder: the image is its ancestor's), so every captured
// image is stored once, at the highest node at its viewpoint.
//
// Reference images (I-frames) sit at every L-th level; every other stored image is a residual
// (P-frame) predicted from the root of its L-level subtree. A subtree root whose image is stored
// higher up is made a reference too, so decoding any image is one reference, one warp and one
// residual.
//
// Value types and pure functions; thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::sea {

enum class NodeKind : std::uint8_t {
  kReference = 0,    // a full image (I-frame)
  kResidual = 1,     // the difference to a prediction from a reference ancestor (P-frame)
  kPlaceholder = 2,  // no image: the image is that of an ancestor at the same viewpoint
};
const char* NodeKindName(NodeKind kind);

inline constexpr std::int32_t kNoNode = -1;

struct TreeNode {
  std::int32_t parent = kNoNode;
  std::array<std::int32_t, 2> children{kNoNode, kNoNode};
  std::uint16_t level = 0;  // depth below the root (root = 0)
  NodeKind kind = NodeKind::kPlaceholder;
  std::uint32_t image = 0;  // the captured image (input index) whose viewpoint this node is at
  // kPlaceholder: the ancestor holding the image; kResidual: the reference it is predicted
  // from; kReference: itself.
  std::int32_t image_node = kNoNode;
  geom::Vec2d position = geom::Vec2d::Zero();
  // Bounding box of the viewpoints of the subtree (min x, min y, max x, max y).
  std::array<double, 4> bounds{0, 0, 0, 0};
  bool leaf() const { return children[0] == kNoNode && children[1] == kNoNode; }
};

enum class CollapsePriority {
  kInverseDistance,  // shortest edge first (the paper's default)
  kResidualEnergy,   // most similar image pair first (energy from a caller's function)
};

struct TreeOptions {
  int levels_per_reference = 5;  // L
  CollapsePriority priority = CollapsePriority::kInverseDistance;
  // kResidualEnergy: energy of the residual between images a and b (lower collapses first).
  std::function<double(std::uint32_t a, std::uint32_t b)> energy;

  // Empty when valid, else what is wrong.
  Status Validate() const;
};

struct Tree {
  std::vector<TreeNode> nodes;  // 2 n - 1 for n images; parents after their children
  std::int32_t root = kNoNode;
  std::vector<std::int32_t> image_owner;  // per image: the node storing it
  int depth = 0;                          // deepest level
  std::size_t collapses = 0;
};

// Builds the tree over the viewpoints (one per captured image, duplicates allowed).
// InvalidArgument for no viewpoints, a non-finite one or invalid options.
Result<Tree> BuildTree(const std::vector<geom::Vec2d>& viewpoints, const TreeOptions& options);

// Checks the invariants: links consistent, one root, levels, every image stored exactly once at
// its highest node, placeholders pointing up at a stored node of the same image, residuals at a
// reference ancestor, references on every L-th level (or serving as a subtree root), bounds.
// Empty when they hold, else the first broken one, naming the node.
std::string CheckTree(const Tree& tree, int levels_per_reference);

}  // namespace soi::sea
