#include "soi/common/raytrace/proxy_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "soi/common/raytrace/embree.hpp"

namespace soi::raytrace {

struct ProxyGeometry::Impl {
  Device device;
  Scene scene;
  std::vector<geom::Vec3d> normals;  // per triangle, proxy frame
  std::size_t triangles = 0;
  double diagonal = 0;
};

Result<ProxyGeometry> ProxyGeometry::Build(const scene::Proxy& proxy) {
  if (proxy.triangles.empty()) {
    return InvalidArgument("proxy: no triangles (expected at least one)");
  }
  const auto nv = static_cast<long long>(proxy.vertices.size());
  for (std::size_t i = 0; i < proxy.vertices.size(); ++i) {
    if (!proxy.vertices[i].allFinite()) {
      return InvalidArgument("proxy: vertex " + std::to_string(i) +
                             " is not finite (expected finite coordinates)");
    }
  }
  auto impl = std::make_shared<Impl>();
  impl->normals.reserve(proxy.triangles.size());
  Eigen::AlignedBox3d box;
  for (std::size_t t = 0; t < proxy.triangles.size(); ++t) {
    const auto& tri = proxy.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || tri[k] >= nv) {
        return InvalidArgument("proxy: triangle " + std::to_string(t) + " vertex " +
                               std::to_string(k) + " is index " + std::to_string(tri[k]) +
                               " (expected 0.." + std::to_string(nv - 1) + ")");
      }
    }
    const geom::Vec3d& a = proxy.vertices[tri[0]];
    const geom::Vec3d& b = proxy.vertices[tri[1]];
    const geom::Vec3d& c = proxy.vertices[tri[2]];
    const geom::Vec3d n = (b - a).cross(c - a);
    const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), 1e-30});
    if (!(n.norm() > 1e-12 * scale)) {
      return InvalidArgument("proxy: triangle " + std::to_string(t) +
                             " has zero area (expected three non-collinear vertices)");
    }
    impl->normals.push_back(n.normalized());
    box.extend(a);
    box.extend(b);
    box.extend(c);
  }
  impl->diagonal = box.diagonal().norm();
  impl->triangles = proxy.triangles.size();

  SOI_ASSIGN_OR_RETURN(impl->device, NewDevice("threads=1", "proxy"));
  SOI_ASSIGN_OR_RETURN(impl->scene, NewScene(impl->device.get(), "proxy"));
  SOI_ASSIGN_OR_RETURN(RTCGeometry geom, NewTriangleMesh<int>(impl->device.get(), proxy.vertices,
                                                              proxy.triangles, "proxy"));
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl->scene.get(), geom);
  rtcReleaseGeometry(geom);
  rtcSetSceneFlags(impl->scene.get(), RTC_SCENE_FLAG_ROBUST);
  rtcCommitScene(impl->scene.get());
  if (rtcGetDeviceError(impl->device.get()) != RTC_ERROR_NONE) {
    return Internal("proxy: Embree scene build failed");
  }
  return ProxyGeometry(std::move(impl));
}

std::size_t ProxyGeometry::triangle_count() const {
  return impl_->triangles;
}
double ProxyGeometry::diagonal() const {
  return impl_->diagonal;
}

bool ProxyGeometry::Intersect(const geom::Vec3d& origin, const geom::Vec3d& direction,
                              const geom::SE3d& proxy_offset, ProxyHit* hit) const {
  // The ray goes into the proxy's frame rather than moving the geometry.
  const geom::SE3d inv = proxy_offset.inverse();
  const geom::Vec3d o = inv * origin;
  const geom::Vec3d d = inv.rotate(direction);
  RTCIntersectContext context{};
  rtcInitIntersectContext(&context);
  RTCRayHit rh = MakeRayHit(o, d);
  rtcIntersect1(impl_->scene.get(), &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID || !std::isfinite(rh.ray.tfar)) return false;
  hit->distance = rh.ray.tfar;
  hit->triangle = rh.hit.primID;
  hit->point = proxy_offset * (o + d * static_cast<double>(rh.ray.tfar));
  hit->normal = proxy_offset.rotate(impl_->normals[rh.hit.primID]);
  return true;
}

void ProxyGeometry::IntersectStream(std::span<const Eigen::Vector3f> origins,
                                    std::span<const Eigen::Vector3f> directions,
                                    const geom::SE3d& proxy_offset, Eigen::Vector3f* points,
                                    Eigen::Vector3f* normals, float* distances) const {
  const std::size_t n = std::min(origins.size(), directions.size());
  if (n == 0) return;
  thread_local std::vector<RTCRayHit> rays;
  rays.resize(n);
  // The registered proxy as given (the common case): no transform either way.
  const bool moved = proxy_offset.translation() != geom::Vec3d::Zero() ||
                     proxy_offset.rotation().coeffs() != Eigen::Quaterniond::Identity().coeffs();
  const geom::SE3d inv = proxy_offset.inverse();
  const Eigen::Matrix3f R_inv = inv.rotationMatrix().cast<float>();
  const Eigen::Vector3f t_inv = inv.translation().cast<float>();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f o = moved ? Eigen::Vector3f(R_inv * origins[i] + t_inv) : origins[i];
    const Eigen::Vector3f d = moved ? Eigen::Vector3f(R_inv * directions[i]) : directions[i];
    RTCRayHit& rh = rays[i];
    rh.ray.org_x = o.x();
    rh.ray.org_y = o.y();
    rh.ray.org_z = o.z();
    rh.ray.dir_x = d.x();
    rh.ray.dir_y = d.y();
    rh.ray.dir_z = d.z();
    rh.ray.tnear = 0.0f;
    // A NaN direction: an empty interval, so Embree skips the ray.
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    if (d.x() != d.x()) {
      rh.ray.dir_x = rh.ray.dir_y = 0.0f;
      rh.ray.dir_z = 1.0f;
      rh.ray.tfar = -1.0f;
    }
    rh.ray.mask = 0xffffffffu;
    rh.ray.flags = 0;
    rh.ray.time = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext context{};
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect1M(impl_->scene.get(), &context, rays.data(), static_cast<unsigned>(n),
                 sizeof(RTCRayHit));
  const Eigen::Matrix3f R = proxy_offset.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = proxy_offset.translation().cast<float>();
  for (std::size_t i = 0; i < n; ++i) {
    const RTCRayHit& rh = rays[i];
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID || !std::isfinite(rh.ray.tfar)) {
      points[i] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
      if (normals != nullptr) normals[i] = Eigen::Vector3f::Zero();
      if (distances != nullptr) distances[i] = 0.0f;
      continue;
    }
    const Eigen::Vector3f o(rh.ray.org_x, rh.ray.org_y, rh.ray.org_z);
    const Eigen::Vector3f d(rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z);
    const Eigen::Vector3f p = o + d * rh.ray.tfar;
    const Eigen::Vector3f nrm = impl_->normals[rh.hit.primID].cast<float>();
    points[i] = moved ? Eigen::Vector3f(R * p + t) : p;
    if (normals != nullptr) normals[i] = moved ? Eigen::Vector3f(R * nrm) : nrm;
    if (distances != nullptr) distances[i] = rh.ray.tfar;
  }
}

}  // namespace soi::raytrace
