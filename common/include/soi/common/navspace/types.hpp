// Vocabulary shared by the three navigation spaces (docs/architecture.md, "The spine"): sample ids,
// the result of a point location and the record of merged duplicate samples. Value types; not
// synchronised.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace soi::nav {

// The caller's stable id of a sample (an image or frame index). Ids are unique per space.
using SampleId = std::uint64_t;
inline constexpr SampleId kNoSample = std::numeric_limits<SampleId>::max();

// How a query point was located.
enum class LocateKind : std::uint8_t {
  kEmpty,        // the space holds no sample: no ids, no weights
  kInside,       // strictly inside a simplex: every weight > 0 up to round-off
  kOnFacet,      // 3-D only: on a triangular face of a tetrahedron (one weight exactly 0)
  kOnEdge,       // on an edge (the weights off the edge are exactly 0)
  kOnVertex,     // on a sample (its weight is exactly 1)
  kOutsideHull,  // outside the convex hull: clamped to the nearest boundary point
};
const char* LocateKindName(LocateKind kind);

// Samples of the simplex that holds the query and their interpolation weights.
// `ids[0..size)` and `weights[0..size)` are valid; weights are >= 0 and sum to 1 (renormalised,
// |sum - 1| <= 1e-15 * size). For a query inside the hull, `size` is the simplex size (3 in the
// plane and on the sphere, 4 in spacetime) and the samples a boundary query lies off have weight 0.
// A clamped query reports the boundary simplex it was moved to (an edge: 2 ids; a hull face of a
// tetrahedralisation: 3 ids). In a degenerate space (all collinear / coplanar / one circle)
// `degenerate` is set and the simplex is the segment (or triangle) of the lower-dimensional hull.
struct Location {
  LocateKind kind = LocateKind::kEmpty;
  bool degenerate = false;  // the space has lower dimension than its ambient one
  bool clamped = false;     // the query was moved onto the hull before interpolating
  int size = 0;
  std::array<SampleId, 4> ids{kNoSample, kNoSample, kNoSample, kNoSample};
  std::array<double, 4> weights{0.0, 0.0, 0.0, 0.0};
  // Distance the query was moved by clamping (0 when not clamped); Euclidean in the plane and in
  // spacetime, the angle in radians on the sphere.
  double clamp_distance = 0.0;

  // Weight of sample `id` in this location (0 when it is not one of the ids).
  double weightOf(SampleId id) const;
};

// A sample whose position coincides with an earlier one's: it shares that sample's vertex.
// The first sample given at a position (in call order; within one bulk call, in input order)
// owns the vertex; later ones become its aliases.
struct DuplicateMerge {
  SampleId alias = kNoSample;
  SampleId vertex = kNoSample;  // the id owning the vertex
  bool operator==(const DuplicateMerge&) const = default;
};

// An edge of the Delaunay graph, a < b.
struct Edge {
  SampleId a = kNoSample;
  SampleId b = kNoSample;
  bool operator==(const Edge&) const = default;
  // clang-tidy 14 reports the 0 it compares the synthesized result with.
  auto operator<=>(const Edge&) const = default;  // NOLINT(modernize-use-nullptr)
};

// A triangle (plane, sphere) of a snapshot: its sample ids counter-clockwise (seen from outside
// the sphere) and, for each i, the index in the same snapshot of the triangle across the edge
// opposite ids[i], or -1 at the hull boundary.
struct Triangle {
  std::array<SampleId, 3> ids{};
  std::array<std::int64_t, 3> neighbours{-1, -1, -1};
};

// A positively oriented tetrahedron of a snapshot; neighbours[i] lies across the face opposite
// ids[i] (-1 at the hull boundary).
struct Tetrahedron {
  std::array<SampleId, 4> ids{};
  std::array<std::int64_t, 4> neighbours{-1, -1, -1, -1};
};

}  // namespace soi::nav
