// A scene object as a triangle mesh: the one tessellation of the primitive shapes that the
// simulator's renderer traces and that the close-up pipeline (host/vdgm) starts its rough model
// from, so the two never disagree about what the true surface is. Pure functions.
#pragma once

#include <array>
#include <filesystem>
#include <utility>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::scene {

struct TriangleMesh {
  std::vector<Vec3d> vertices;
  std::vector<std::array<int, 3>> faces;  // counter-clockwise seen from outside
};

// Tessellation resolution of the round shapes.
inline constexpr int kCylinderSegments = 128;
inline constexpr int kSphereRings = 48;
inline constexpr int kSphereSegments = 96;

// The object's surface in its own frame (Object's conventions: box and cylinder on their base,
// a sphere about its centre, a mesh as given). kInvalidArgument naming the face for a mesh
// index out of range.
Result<TriangleMesh> ObjectMeshLocal(const Object& object);
// The same in the world frame (object.pose applied).
Result<TriangleMesh> ObjectMeshWorld(const Object& object);

// Unit area-weighted vertex normals (the sum of the adjacent faces' cross products, normalised;
// zero for a vertex no face with area touches). Indices must be in range.
std::vector<Vec3d> VertexNormals(const TriangleMesh& mesh);
// The axis-aligned bounds of the vertices (lo, hi); both zero for an empty mesh.
std::pair<Vec3d, Vec3d> Bounds(const TriangleMesh& mesh);

// Wavefront OBJ: "v x y z" and "f a b c" lines (1-based), written through a temporary and a
// rename.
Status WriteObj(const std::filesystem::path& path, const TriangleMesh& mesh);
// The OBJ subset every mesh file here uses: "v x y z" and "f i j k ..." (1-based or negative
// indices, "i/t/n" forms; polygons fanned; other records ignored). Errors name the file and line;
// files over 64 MiB are refused.
Result<TriangleMesh> ReadObj(const std::filesystem::path& path);

}  // namespace soi::scene
