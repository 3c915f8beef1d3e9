// scene::Proxy (the coarse polygonal model of the scene) built for ray queries with Embree 3:
// what the proxy warp casts its target rays onto, one at a time or as a ray stream.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::raytrace {

// One ray's first proxy hit.
struct ProxyHit {
  float distance = std::numeric_limits<float>::infinity();  // along the unit direction
  std::uint32_t triangle = kNoTriangle;
  geom::Vec3d point = geom::Vec3d::Zero();   // world frame
  geom::Vec3d normal = geom::Vec3d::Zero();  // unit geometric normal, world frame
  static constexpr std::uint32_t kNoTriangle = 0xffffffffu;
  bool hit() const { return triangle != kNoTriangle; }
};

// scene::Proxy built for ray queries (Embree 3). Immutable after Build; every const member is
// thread-safe (Embree's intersection queries are). Copies share the built geometry.
class ProxyGeometry {
 public:
  // InvalidArgument naming the bad triangle (an index out of range, a non-finite vertex, zero
  // area) or an empty proxy; kInternal when Embree fails.
  static Result<ProxyGeometry> Build(const scene::Proxy& proxy);

  // The first hit of a world ray (unit direction) on the proxy placed at `proxy_offset`
  // (p_world = proxy_offset * p_proxy); false when it hits nothing.
  bool Intersect(const geom::Vec3d& origin, const geom::Vec3d& direction,
                 const geom::SE3d& proxy_offset, ProxyHit* hit) const;
  // The same with the proxy as given.
  bool Intersect(const geom::Vec3d& origin, const geom::Vec3d& direction, ProxyHit* hit) const {
    return Intersect(origin, direction, geom::SE3d(), hit);
  }

  // Many rays at once, as one Embree ray stream (what silhouette cells cast): ray i from
  // origins[i] along directions[i] (world frame, unit; a NaN direction is no ray). points[i]
  // is the hit (NaN on a miss), normals[i] its unit normal, distances[i] the distance along
  // the ray (any of normals/distances may be null). The spans have equal sizes.
  void IntersectStream(std::span<const Eigen::Vector3f> origins,
                       std::span<const Eigen::Vector3f> directions, const geom::SE3d& proxy_offset,
                       Eigen::Vector3f* points, Eigen::Vector3f* normals, float* distances) const;

  std::size_t triangle_count() const;
  // The bounding box's diagonal (metres), the scale of depth comparisons.
  double diagonal() const;

  struct Impl;

 private:
  explicit ProxyGeometry(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const Impl> impl_;
};

}  // namespace soi::raytrace
