#include "soi/common/raytrace/embree.hpp"

#include <cstdint>
#include <string>

namespace soi::raytrace {

Result<Device> NewDevice(const char* config, const char* what) {
  Device d(rtcNewDevice(config));
  if (!d) return Internal(std::string(what) + ": Embree device creation failed");
  return d;
}

Result<Scene> NewScene(RTCDevice device, const char* what) {
  Scene s(rtcNewScene(device));
  if (!s) return Internal(std::string(what) + ": Embree scene creation failed");
  return s;
}

RTCRayHit MakeRayHit(const geom::Vec3d& origin, const geom::Vec3d& direction, double tnear,
                     double tfar) {
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(origin.x());
  rh.ray.org_y = static_cast<float>(origin.y());
  rh.ray.org_z = static_cast<float>(origin.z());
  rh.ray.dir_x = static_cast<float>(direction.x());
  rh.ray.dir_y = static_cast<float>(direction.y());
  rh.ray.dir_z = static_cast<float>(direction.z());
  rh.ray.tnear = static_cast<float>(tnear);
  rh.ray.tfar = static_cast<float>(tfar);
  rh.ray.time = 0;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

template <class Index>
Result<RTCGeometry> NewTriangleMesh(RTCDevice device, std::span<const geom::Vec3d> vertices,
                                    std::span<const std::array<Index, 3>> triangles,
                                    const char* what) {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  if (g == nullptr) return Internal(std::string(what) + ": Embree geometry creation failed");
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
      g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertices.size()));
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), triangles.size()));
  if (vb == nullptr || ib == nullptr) {
    rtcReleaseGeometry(g);
    return Internal(std::string(what) + ": Embree buffer allocation failed");
  }
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    for (std::size_t k = 0; k < 3; ++k)
      vb[3 * i + k] = static_cast<float>(vertices[i][static_cast<Eigen::Index>(k)]);
  }
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (std::size_t k = 0; k < 3; ++k) ib[3 * t + k] = static_cast<unsigned>(triangles[t][k]);
  }
  return g;
}

template Result<RTCGeometry> NewTriangleMesh<int>(RTCDevice, std::span<const geom::Vec3d>,
                                                  std::span<const std::array<int, 3>>, const char*);
template Result<RTCGeometry> NewTriangleMesh<unsigned>(RTCDevice, std::span<const geom::Vec3d>,
                                                       std::span<const std::array<unsigned, 3>>,
                                                       const char*);

}  // namespace soi::raytrace
