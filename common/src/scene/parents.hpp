// The objects' parent links by index, shared by the motion evaluation and the validator.
#pragma once

#include <cstddef>
#include <vector>

#include "soi/common/scene/scene.hpp"

namespace soi::scene::detail {

struct ParentTree {
  // Index of the object each one's motion.parent names (the first of that name), -1 for the
  // world or an unknown name.
  std::vector<int> named;
  // `named` with the link that closes each cycle cut (-1), so every chain ends at the world.
  std::vector<int> parent;
  // Every index once, each after its parent: a pass in this order sees parents first.
  std::vector<std::size_t> order;
};

ParentTree ParentsOf(const Scene& scene);

}  // namespace soi::scene::detail
