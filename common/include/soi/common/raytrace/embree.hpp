// Embree 3 plumbing shared by every ray caster of the project (the proxy warp's ProxyGeometry
// and the simulator's ray-traced camera): owned devices and scenes, and triangle meshes built
// from the scene model's double-precision vertices. Embree itself is the ray tracer; this is
// only what both callers would otherwise write twice.
//
// Thread-safety: as Embree's: building is single-threaded, queries on a committed scene are
// thread-safe.
#pragma once

#include <embree3/rtcore.h>

#include <array>
#include <limits>
#include <memory>
#include <span>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::raytrace {

struct DeviceDeleter {
  void operator()(RTCDeviceTy* d) const { rtcReleaseDevice(d); }
};
struct SceneDeleter {
  void operator()(RTCSceneTy* s) const { rtcReleaseScene(s); }
};
using Device = std::unique_ptr<RTCDeviceTy, DeviceDeleter>;
using Scene = std::unique_ptr<RTCSceneTy, SceneDeleter>;

// A device with Embree's configuration string (nullptr: Embree's defaults). kInternal when
// Embree cannot start; `what` names the caller in the message.
Result<Device> NewDevice(const char* config, const char* what);
// An empty scene on `device`.
Result<Scene> NewScene(RTCDevice device, const char* what);

// A triangle geometry with its vertex (float3) and index (uint3) buffers filled, not yet
// committed, so the caller can set user data and filters first. Indices must be in range (the
// caller checks: it names the bad triangle better). The caller owns the returned reference
// (rtcReleaseGeometry after attaching it). kInternal when Embree cannot allocate.
template <class Index>
Result<RTCGeometry> NewTriangleMesh(RTCDevice device, std::span<const geom::Vec3d> vertices,
                                    std::span<const std::array<Index, 3>> triangles,
                                    const char* what);

// One ray from `origin` along `direction` over [tnear, tfar], with no hit yet: what
// rtcIntersect1 takes (positions rounded to float, as Embree works in).
RTCRayHit MakeRayHit(const geom::Vec3d& origin, const geom::Vec3d& direction, double tnear = 0,
                     double tfar = std::numeric_limits<double>::infinity());

}  // namespace soi::raytrace
