#include "soi/host/render/proxy_warp.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace soi::render {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct DeviceDeleter {
  void operator()(RTCDevice d) const { rtcReleaseDevice(d); }
};
struct SceneDeleter {
  void operator()(RTCScene s) const { rtcReleaseScene(s); }
};

}  // namespace

struct ProxyGeometry::Impl {
  std::unique_ptr<RTCDeviceTy, DeviceDeleter> device;
  std::unique_ptr<RTCSceneTy, SceneDeleter> scene;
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

  impl->device.reset(rtcNewDevice("threads=1"));
  if (!impl->device) return Internal("proxy: Embree device creation failed");
  impl->scene.reset(rtcNewScene(impl->device.get()));
  RTCGeometry geom = rtcNewGeometry(impl->device.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                         RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                         proxy.vertices.size()));
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                                            RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                            proxy.triangles.size()));
  if (vb == nullptr || ib == nullptr) {
    rtcReleaseGeometry(geom);
    return Internal("proxy: Embree buffer allocation failed");
  }
  for (std::size_t i = 0; i < proxy.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) vb[3 * i + k] = static_cast<float>(proxy.vertices[i][k]);
  }
  for (std::size_t t = 0; t < proxy.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) ib[3 * t + k] = static_cast<unsigned>(proxy.triangles[t][k]);
  }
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
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xffffffffu;
  rh.ray.flags = 0;
  rh.ray.time = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene.get(), &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID || !std::isfinite(rh.ray.tfar)) return false;
  hit->distance = rh.ray.tfar;
  hit->triangle = rh.hit.primID;
  hit->point = proxy_offset * (o + d * static_cast<double>(rh.ray.tfar));
  hit->normal = proxy_offset.rotate(impl_->normals[rh.hit.primID]);
  return true;
}

Status WarpOptions::Validate() const {
  if (grid_step < 1 || grid_step > 4096) {
    return InvalidArgument("warp options: grid_step is " + std::to_string(grid_step) +
                           " (expected 1..4096)");
  }
  if (!(max_offset_ratio > 0) || !std::isfinite(max_offset_ratio)) {
    return InvalidArgument("warp options: max_offset_ratio must be finite and > 0");
  }
  if (!(max_normal_angle_deg >= 0 && max_normal_angle_deg <= 180)) {
    return InvalidArgument("warp options: max_normal_angle_deg must be in 0..180");
  }
  if (!proxy_offset.translation().allFinite() || !proxy_offset.rotation().coeffs().allFinite()) {
    return InvalidArgument("warp options: proxy_offset is not finite");
  }
  return Status::Ok();
}

namespace {

// A world point as floats, NaN for none.
Eigen::Vector3f NoPoint() {
  return Eigen::Vector3f::Constant(kNaN);
}

struct CornerHit {
  bool hit = false;
  float depth = 0;
  geom::Vec3d point;
  geom::Vec3d normal;
};

bool TraceTarget(const ProxyGeometry& proxy, const View& target, const WarpOptions& options,
                 double x, double y, ProxyHit* hit) {
  camera::Ray ray;
  if (!target.camera->Unproject({x, y}, &ray)) return false;
  const geom::Vec3d o = target.T_world_camera * ray.origin;
  const geom::Vec3d d = target.T_world_camera.rotate(ray.direction);
  return proxy.Intersect(o, d, options.proxy_offset, hit);
}

}  // namespace

ProxyHits CastProxyHits(const ProxyGeometry& proxy, const View& target,
                        const WarpOptions& options) {
  if (target.camera == nullptr) throw std::invalid_argument("CastProxyHits: target camera is null");
  if (Status s = options.Validate(); !s.ok()) throw std::invalid_argument(s.ToString());
  ProxyHits h;
  h.width = target.camera->width();
  h.height = target.camera->height();
  h.step = options.grid_step;
  h.grid_w = (h.width - 1 + h.step - 1) / h.step + 1;
  h.grid_h = (h.height - 1 + h.step - 1) / h.step + 1;
  if (h.width == 1) h.grid_w = 1;
  if (h.height == 1) h.grid_h = 1;
  const auto gx = [&](int i) { return std::min(i * h.step, h.width - 1); };
  const auto gy = [&](int j) { return std::min(j * h.step, h.height - 1); };
  h.grid_points.assign(static_cast<std::size_t>(h.grid_w) * h.grid_h, NoPoint());
  std::vector<CornerHit> corners(h.grid_points.size());
  for (int j = 0; j < h.grid_h; ++j) {
    for (int i = 0; i < h.grid_w; ++i) {
      ProxyHit hit;
      const std::size_t k = static_cast<std::size_t>(j) * h.grid_w + i;
      if (TraceTarget(proxy, target, options, gx(i), gy(j), &hit)) {
        h.grid_points[k] = hit.point.cast<float>();
        corners[k] = {true, hit.distance, hit.point, hit.normal};
      }
    }
  }
  const double cos_max = std::cos(options.max_normal_angle_deg * M_PI / 180.0);
  const int cw = std::max(h.grid_w - 1, 1), ch = std::max(h.grid_h - 1, 1);
  h.cell_refined.assign(static_cast<std::size_t>(cw) * ch, 0);
  bool any_refined = false;
  for (int j = 0; j + 1 < h.grid_h; ++j) {
    for (int i = 0; i + 1 < h.grid_w; ++i) {
      const CornerHit* c[4] = {&corners[static_cast<std::size_t>(j) * h.grid_w + i],
                               &corners[static_cast<std::size_t>(j) * h.grid_w + i + 1],
                               &corners[static_cast<std::size_t>(j + 1) * h.grid_w + i],
                               &corners[static_cast<std::size_t>(j + 1) * h.grid_w + i + 1]};
      int hits = 0;
      const CornerHit* first = nullptr;
      for (const CornerHit* k : c) {
        if (!k->hit) continue;
        ++hits;
        if (first == nullptr) first = k;
      }
      if (hits == 0) continue;  // outside the view or looking at nothing: stays empty
      bool same_surface = true;
      for (const CornerHit* k : c) {
        if (!k->hit || k == first) continue;
        const double offset = std::abs(first->normal.dot(k->point - first->point));
        if (k->normal.dot(first->normal) < cos_max ||
            offset > options.max_offset_ratio * std::min(first->depth, k->depth)) {
          same_surface = false;
        }
      }
      const bool refine = hits < 4 || !same_surface;
      if (refine) {
        h.cell_refined[static_cast<std::size_t>(j) * cw + i] = 1;
        any_refined = true;
      }
    }
  }
  if (any_refined) {
    h.pixel_points.assign(static_cast<std::size_t>(h.width) * h.height, NoPoint());
    for (int j = 0; j + 1 < h.grid_h; ++j) {
      for (int i = 0; i + 1 < h.grid_w; ++i) {
        if (!h.cell_refined[static_cast<std::size_t>(j) * cw + i]) continue;
        for (int y = gy(j); y <= gy(j + 1); ++y) {
          for (int x = gx(i); x <= gx(i + 1); ++x) {
            const std::size_t p = static_cast<std::size_t>(y) * h.width + x;
            if (h.pixel_points[p].x() == h.pixel_points[p].x()) continue;  // shared border
            ProxyHit hit;
            if (TraceTarget(proxy, target, options, x, y, &hit)) {
              h.pixel_points[p] = hit.point.cast<float>();
            }
            ++h.refined_pixels;
          }
        }
      }
    }
  }
  return h;
}

namespace {

// The source pixel of a world point, or NaN.
inline void ProjectInto(const camera::CameraModel& cam, const geom::SE3d& T_camera_world,
                        const Eigen::Vector3f& p, float* sx, float* sy) {
  *sx = kNaN;
  *sy = kNaN;
  if (!(p.x() == p.x())) return;
  Eigen::Vector2d px;
  if (!cam.Project(T_camera_world * p.cast<double>(), &px) || !cam.InImage(px)) return;
  *sx = static_cast<float>(px.x());
  *sy = static_cast<float>(px.y());
}

}  // namespace

WarpField ComputeWarpFieldFromHits(const ProxyHits& hits, const View& source) {
  if (source.camera == nullptr) {
    throw std::invalid_argument("ComputeWarpFieldFromHits: source camera is null");
  }
  const camera::CameraModel& cam = *source.camera;
  const geom::SE3d T_cw = source.T_world_camera.inverse();
  WarpField f;
  f.width = hits.width;
  f.height = hits.height;
  f.refined_pixels = hits.refined_pixels;
  const std::size_t n = static_cast<std::size_t>(f.width) * f.height;
  f.map_x.assign(n, kNaN);
  f.map_y.assign(n, kNaN);
  std::vector<float> gsx(hits.grid_points.size()), gsy(hits.grid_points.size());
  for (std::size_t k = 0; k < hits.grid_points.size(); ++k) {
    ProjectInto(cam, T_cw, hits.grid_points[k], &gsx[k], &gsy[k]);
  }
  const int step = hits.step;
  const auto gx = [&](int i) { return std::min(i * step, f.width - 1); };
  const auto gy = [&](int j) { return std::min(j * step, f.height - 1); };
  const int cw = std::max(hits.grid_w - 1, 1);
  if (hits.grid_w == 1 || hits.grid_h == 1) {
    // A one-pixel-wide view: the grid points are every pixel along it.
    for (int j = 0; j < hits.grid_h; ++j) {
      for (int i = 0; i < hits.grid_w; ++i) {
        const std::size_t k = static_cast<std::size_t>(j) * hits.grid_w + i;
        const std::size_t p = static_cast<std::size_t>(gy(j)) * f.width + gx(i);
        f.map_x[p] = gsx[k];
        f.map_y[p] = gsy[k];
      }
    }
    return f;
  }
  for (int j = 0; j + 1 < hits.grid_h; ++j) {
    for (int i = 0; i + 1 < hits.grid_w; ++i) {
      const int x0 = gx(i), x1 = gx(i + 1), y0 = gy(j), y1 = gy(j + 1);
      if (hits.cell_refined[static_cast<std::size_t>(j) * cw + i]) {
        for (int y = y0; y <= y1; ++y) {
          for (int x = x0; x <= x1; ++x) {
            const std::size_t p = static_cast<std::size_t>(y) * f.width + x;
            ProjectInto(cam, T_cw, hits.pixel_points[p], &f.map_x[p], &f.map_y[p]);
          }
        }
        continue;
      }
      const std::size_t k00 = static_cast<std::size_t>(j) * hits.grid_w + i;
      const std::size_t k10 = k00 + 1, k01 = k00 + hits.grid_w, k11 = k01 + 1;
      // A corner the source does not see (behind it, off its image) makes the cell per pixel
      // too: project each pixel's interpolated point instead of interpolating coordinates.
      const bool all = gsx[k00] == gsx[k00] && gsx[k10] == gsx[k10] && gsx[k01] == gsx[k01] &&
                       gsx[k11] == gsx[k11];
      const float inv_w = 1.0f / static_cast<float>(x1 - x0);
      const float inv_h = 1.0f / static_cast<float>(y1 - y0);
      for (int y = y0; y <= y1; ++y) {
        const float v = static_cast<float>(y - y0) * inv_h;
        for (int x = x0; x <= x1; ++x) {
          const float u = static_cast<float>(x - x0) * inv_w;
          const std::size_t p = static_cast<std::size_t>(y) * f.width + x;
          const float w00 = (1 - u) * (1 - v), w10 = u * (1 - v), w01 = (1 - u) * v, w11 = u * v;
          if (all) {
            f.map_x[p] = w00 * gsx[k00] + w10 * gsx[k10] + w01 * gsx[k01] + w11 * gsx[k11];
            f.map_y[p] = w00 * gsy[k00] + w10 * gsy[k10] + w01 * gsy[k01] + w11 * gsy[k11];
          } else {
            const Eigen::Vector3f q = w00 * hits.grid_points[k00] + w10 * hits.grid_points[k10] +
                                      w01 * hits.grid_points[k01] + w11 * hits.grid_points[k11];
            ProjectInto(cam, T_cw, q, &f.map_x[p], &f.map_y[p]);
          }
        }
      }
    }
  }
  return f;
}

WarpField ComputeWarpField(const ProxyGeometry& proxy, const View& target, const View& source,
                           const WarpOptions& options) {
  return ComputeWarpFieldFromHits(CastProxyHits(proxy, target, options), source);
}

WarpField ComputeRotationField(const View& target, const View& source) {
  if (target.camera == nullptr || source.camera == nullptr) {
    throw std::invalid_argument("ComputeRotationField: camera is null");
  }
  WarpField f;
  f.width = target.camera->width();
  f.height = target.camera->height();
  const std::size_t n = static_cast<std::size_t>(f.width) * f.height;
  f.map_x.assign(n, kNaN);
  f.map_y.assign(n, kNaN);
  // Source-from-target rotation; translations are ignored (the scene at infinity).
  const Eigen::Quaterniond q =
      source.T_world_camera.rotation().conjugate() * target.T_world_camera.rotation();
  const Eigen::Matrix3d R = q.toRotationMatrix();
  camera::Ray ray;
  Eigen::Vector2d px;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      if (!target.camera->Unproject({x, y}, &ray)) continue;
      if (!source.camera->Project(R * ray.direction, &px) || !source.camera->InImage(px)) continue;
      const std::size_t p = static_cast<std::size_t>(y) * f.width + x;
      f.map_x[p] = static_cast<float>(px.x());
      f.map_y[p] = static_cast<float>(px.y());
    }
  }
  return f;
}

void ApplyWarp(const image::Image& source, const WarpField& field, image::Image& out,
               image::Image* coverage) {
  if (source.format() != image::PixelFormat::kRgb8 || source.empty()) {
    throw std::invalid_argument("ApplyWarp: source must be a non-empty RGB8 image");
  }
  if (field.map_x.size() != static_cast<std::size_t>(field.width) * field.height ||
      field.map_y.size() != field.map_x.size()) {
    throw std::invalid_argument("ApplyWarp: field maps do not match its size");
  }
  if (!out.Reset(field.width, field.height, image::PixelFormat::kRgb8).ok()) {
    throw std::invalid_argument("ApplyWarp: bad field size");
  }
  if (coverage != nullptr) {
    (void)coverage->Reset(field.width, field.height, image::PixelFormat::kGray8);
  }
  const int sw = source.width(), sh = source.height();
  for (int y = 0; y < field.height; ++y) {
    std::uint8_t* o = out.row(y);
    std::uint8_t* m = coverage != nullptr ? coverage->row(y) : nullptr;
    const float* mx = field.map_x.data() + static_cast<std::size_t>(y) * field.width;
    const float* my = field.map_y.data() + static_cast<std::size_t>(y) * field.width;
    for (int x = 0; x < field.width; ++x) {
      const float fx = mx[x], fy = my[x];
      // The half-pixel border repeats the edge pixels (camera_model.hpp pixel convention).
      if (!(fx >= -0.5f && fy >= -0.5f && fx <= sw - 0.5f && fy <= sh - 0.5f)) {
        o[3 * x] = o[3 * x + 1] = o[3 * x + 2] = 0;
        if (m) m[x] = 0;
        continue;
      }
      const float cx = std::clamp(fx, 0.0f, static_cast<float>(sw - 1));
      const float cy = std::clamp(fy, 0.0f, static_cast<float>(sh - 1));
      const int x0 = std::min(static_cast<int>(cx), sw - 1);
      const int y0 = std::min(static_cast<int>(cy), sh - 1);
      const int x1 = std::min(x0 + 1, sw - 1), y1 = std::min(y0 + 1, sh - 1);
      const float ax = cx - static_cast<float>(x0), ay = cy - static_cast<float>(y0);
      const std::uint8_t* r0 = source.row(y0);
      const std::uint8_t* r1 = source.row(y1);
      for (int c = 0; c < 3; ++c) {
        const float top = r0[3 * x0 + c] + ax * (r0[3 * x1 + c] - r0[3 * x0 + c]);
        const float bot = r1[3 * x0 + c] + ax * (r1[3 * x1 + c] - r1[3 * x0 + c]);
        o[3 * x + c] = static_cast<std::uint8_t>(top + ay * (bot - top) + 0.5f);
      }
      if (m) m[x] = 255;
    }
  }
}

}  // namespace soi::render
