#include "soi/common/navspace/types.hpp"

namespace soi::nav {

const char* LocateKindName(LocateKind kind) {
  switch (kind) {
    case LocateKind::kEmpty: return "empty";
    case LocateKind::kInside: return "inside";
    case LocateKind::kOnFacet: return "on facet";
    case LocateKind::kOnEdge: return "on edge";
    case LocateKind::kOnVertex: return "on vertex";
    case LocateKind::kOutsideHull: return "outside hull";
  }
  return "unknown";
}

double Location::weightOf(SampleId id) const {
  for (int i = 0; i < size; ++i) {
    if (ids[static_cast<std::size_t>(i)] == id) return weights[static_cast<std::size_t>(i)];
  }
  return 0.0;
}

}  // namespace soi::nav
