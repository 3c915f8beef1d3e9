#include "soi/hw_sim/render/renderer.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <deque>
#include <limits>
#include <list>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "soi/common/raytrace/embree.hpp"
#include "soi/common/scene/object_mesh.hpp"
#include "soi/hw_sim/render/tag_pattern.hpp"
#include "soi/hw_sim/render/texture.hpp"

namespace soi::sim {

using geom::Vec2d;
using geom::Vec3d;

namespace {

// Tags stand this far in front of their wall so that the wall never wins the depth test.
constexpr double kTagStandoff = 1e-4;
// Offset of secondary ray origins from a surface, metres.
constexpr double kRayEpsilon = 1e-4;
// Printed tag cells and their backs.
constexpr double kTagWhite = 0.85;
constexpr double kTagBlack = 0.03;
constexpr double kTagBack = 0.7;

enum class UvMode { kPlane, kObjectLocal, kCylinder, kSphere, kTag };

// What the renderer knows about one Embree geometry (index = geomID).
struct GeometryInfo {
  SurfaceId id;
  int material = -1;  // index into Scene::materials; -1 for tags
  UvMode uv = UvMode::kPlane;
  Vec3d origin = Vec3d::Zero(), axis_u = Vec3d::UnitX(), axis_v = Vec3d::UnitY();  // kPlane
  geom::SE3d T_object_world;  // object-local and tag modes
  bool smooth = false;        // cylinder / sphere: analytic normals
  bool cull_back = false;     // walls: invisible from behind (shared walls are declared twice)
  Vec3d front = Vec3d::Zero();
  int tag = -1;  // index into the tag patterns
  double tag_size = 0;
  // The room the surface belongs to (its walls are the candidate occluders of shadow rays from
  // it); -1 when unknown.
  int room = -1;
  // Walls: the solid quads, (s0, s1, z0, z1) along axis_u and up from origin, and the length of
  // the diagonal the quad is split along, from (s0, z0) to (s1, z1).
  std::vector<std::array<double, 5>> rects;
  // Double-precision copies of the triangles, for exact hit distances.
  std::vector<Vec3d> verts;
  std::vector<std::array<unsigned, 3>> tris;
  // Per triangle: (v1 - v0) x (v2 - v0), its norm and its direction (what Finish needs).
  struct Plane {
    Vec3d n, unit;
    double norm;
  };
  std::vector<Plane> planes;
};

struct LightInfo {
  Vec3d position;
  Vec3d power;  // colour * intensity (* area for area lights)
  bool area = false;
  Vec3d normal = Vec3d::Zero();
  // Per room: the walls of that room the light is behind (by more than the proof margin), with
  // the light's signed distance from the wall's plane (< 0). A shadow ray from inside the room
  // to the light crosses their planes; where it crosses a solid quad, it is occluded for sure.
  struct Blocker {
    double ox, oy;  // the wall's origin (floor level)
    double fx, fy;  // its unit normal towards its room (walls are vertical)
    double ux, uy;  // its unit direction along the floor
    double light_side;
    // The wall's solid quads shrunk by the margin (s0, s1, z0, z1), and for the test against
    // their diagonal: s0, z0, s1 - s0, z1 - z0 and margin x the diagonal's length.
    struct Rect {
      double s_lo, s_hi, z_lo, z_hi;
      double s0, z0, ds, dz, limit;
    };
    std::vector<Rect> rects;
  };
  std::vector<std::vector<Blocker>> blockers;
};

void CullBackFilter(const RTCFilterFunctionNArguments* args) {
  const auto* info = static_cast<const GeometryInfo*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const double d = RTCRayN_dir_x(args->ray, args->N, i) * info->front.x() +
                     RTCRayN_dir_y(args->ray, args->N, i) * info->front.y() +
                     RTCRayN_dir_z(args->ray, args->N, i) * info->front.z();
    if (d > 0) args->valid[i] = 0;
  }
}

// Rays traced together, and the scratch space of their shading. Inputs: count, o, d, valid,
// spread (the angle one pixel or sample subtends along the ray, for texture filtering). Outputs:
// hit, hits, color.
struct RayBatch {
  int count = 0;
  std::vector<Vec3d> o, d, color, albedo;
  std::vector<double> spread;
  std::vector<std::uint8_t> valid, hit;
  std::vector<SurfaceHit> hits;
  std::vector<const GeometryInfo*> info;
  std::vector<const scene::Material*> mat;
  // Shadow queries of one light: the ray's index, origin, direction, E n.l and length.
  std::vector<int> q_ray;
  std::vector<Vec3d> q_org, q_to, q_term;
  std::vector<double> q_dist;

  void Resize(int n) {
    count = n;
    const auto m = static_cast<std::size_t>(n);
    if (o.size() >= m) return;
    for (auto* v : {&o, &d, &color, &albedo, &q_org, &q_to, &q_term}) v->resize(m);
    spread.resize(m);
    q_dist.resize(m);
    valid.resize(m);
    hit.resize(m);
    hits.resize(m);
    info.resize(m);
    mat.resize(m);
    q_ray.resize(m);
  }
};

// Counter-based random numbers: a value depends only on (seed, pixel, sample, stream).
std::uint64_t SplitMix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
double Uniform(std::uint64_t seed, std::uint64_t pixel, std::uint64_t sample,
               std::uint64_t stream) {
  const std::uint64_t h =
      SplitMix(SplitMix(SplitMix(seed ^ 0x6a09e667f3bcc909ULL) ^ pixel) ^ (sample << 8 | stream));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}
double Gaussian(std::uint64_t seed, std::uint64_t pixel, std::uint64_t stream) {
  const double u1 = 1.0 - Uniform(seed, pixel, 0xffffff, stream);  // (0, 1]
  const double u2 = Uniform(seed, pixel, 0xfffffe, stream);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

// Linear [0, 1] -> sRGB 8 bit, tabulated (a pow per channel would dominate the frame time).
class SrgbTable {
 public:
  static constexpr int kSize = 1 << 14;
  SrgbTable() {
    for (int i = 0; i < kSize; ++i) {
      const double c = (i + 0.5) / kSize;
      const double s = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
      table_[static_cast<std::size_t>(i)] =
          static_cast<std::uint8_t>(std::clamp(std::lround(s * 255.0), 0L, 255L));
    }
  }
  std::uint8_t operator()(double linear) const {
    if (!(linear > 0)) return 0;
    if (linear >= 1) return 255;
    return table_[static_cast<std::size_t>(linear * kSize)];
  }

 private:
  std::array<std::uint8_t, kSize> table_{};
};

const SrgbTable& Srgb() {
  static const SrgbTable table;
  return table;
}

// The camera-frame ray of every pixel centre of one camera (what CameraModel::Unproject gives),
// computed once: the simulator renders thousands of frames through the same camera. Keyed by the
// model name, image size and parameter values, which determine Unproject completely.
struct RayTable {
  std::string model;
  int width = 0, height = 0;
  std::vector<double> params;
  bool central = true;
  std::vector<Vec3d> dirs;     // width * height, row-major; unused where !valid
  std::vector<Vec3d> origins;  // empty for central models (every origin is 0)
  std::vector<std::uint8_t> valid;

  bool Matches(const camera::CameraModel& c) const {
    const auto p = c.Parameters();
    return c.width() == width && c.height() == height && model == c.ModelName() &&
           std::equal(p.begin(), p.end(), params.begin(), params.end());
  }
};

// Runs body(y, state) for y in [0, rows) on `threads` threads (the caller's included), rows
// handed out `chunk` at a time through an atomic counter; each thread has its own State (scratch
// buffers, so that the inner loops never allocate).
template <typename State, typename Body>
void ParallelRows(int rows, int threads, int chunk, const Body& body) {
  std::atomic<int> next{0};
  auto worker = [&] {
    State state{};
    for (;;) {
      const int y0 = next.fetch_add(chunk);
      if (y0 >= rows) return;
      for (int y = y0; y < std::min(rows, y0 + chunk); ++y) body(y, state);
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
}

}  // namespace

const char* SurfaceKindName(SurfaceKind kind) {
  switch (kind) {
    case SurfaceKind::kNone: return "none";
    case SurfaceKind::kWall: return "wall";
    case SurfaceKind::kFloor: return "floor";
    case SurfaceKind::kCeiling: return "ceiling";
    case SurfaceKind::kObject: return "object";
    case SurfaceKind::kFiducial: return "fiducial";
  }
  return "?";
}

Status RenderOptions::Validate() const {
  auto bad = [](const std::string& field, const std::string& expected, double v) {
    return InvalidArgument("RenderOptions." + field + " = " + std::to_string(v) + ": expected " +
                           expected);
  };
  if (samples_per_pixel < 1 || samples_per_pixel > 1024) {
    return bad("samples_per_pixel", "1..1024", samples_per_pixel);
  }
  if (!(gain > 0) || !std::isfinite(gain)) return bad("gain", "a finite value > 0", gain);
  if (!(shutter > 0) || !std::isfinite(shutter))
    return bad("shutter", "a finite value > 0", shutter);
  if (!(read_noise >= 0) || !std::isfinite(read_noise)) {
    return bad("read_noise", "a finite value >= 0", read_noise);
  }
  if (!(shot_noise >= 0) || !std::isfinite(shot_noise)) {
    return bad("shot_noise", "a finite value >= 0", shot_noise);
  }
  if (!(vignetting >= 0 && vignetting <= 10)) return bad("vignetting", "0..10", vignetting);
  if (threads < 0 || threads > 256) return bad("threads", "0..256 (0 = all cores)", threads);
  return Status::Ok();
}

struct SceneRenderer::Impl {
  scene::Scene scene;
  raytrace::Device device;
  raytrace::Scene rtc;
  std::deque<GeometryInfo> geoms;  // deque: stable addresses for Embree's user pointers
  std::vector<TagPattern> tags;
  std::vector<LightInfo> lights;
  Vec3d ambient = Vec3d::Zero();
  std::size_t triangles = 0;
  std::string error;  // the last Embree error, if any
  // Ray tables of the cameras rendered most recently, newest first (shared: a frame in flight
  // keeps its table while another thread replaces the cache entry).
  // At most this many pixels in all the cached tables together (24 bytes each, 48 for
  // non-central models); a camera larger than this is unprojected pixel by pixel.
  static constexpr std::size_t kRayTablePixels = std::size_t{8} << 20;
  mutable std::mutex tables_mutex;
  mutable std::list<std::shared_ptr<const RayTable>> tables;

  // The table of `camera`, or null for one too large to tabulate.
  std::shared_ptr<const RayTable> Rays(const camera::CameraModel& camera, int threads) const;

  // Shadow rays that certainly hit a wall are not traced: the segment from a surface point to a
  // light crosses a solid wall quad at least `proof_margin` from the quad's edges, its diagonal
  // and the segment's ends, where Embree's float test cannot miss it. The result is the same as
  // tracing; only the cost goes (most lights of a multi-room scene are in other rooms).
  double proof_margin = 1e-3;
  bool ProvenOccluded(const LightInfo& light, int room, const Vec3d& p) const;

  void AddMesh(GeometryInfo info) {
    auto mesh =
        raytrace::NewTriangleMesh<unsigned>(device.get(), info.verts, info.tris, "renderer");
    if (!mesh.ok()) {
      error = mesh.status().message();
      return;
    }
    RTCGeometry g = *mesh;
    triangles += info.tris.size();
    info.planes.reserve(info.tris.size());
    for (const auto& tri : info.tris) {
      const Vec3d& v0 = info.verts[tri[0]];
      const Vec3d n = (info.verts[tri[1]] - v0).cross(info.verts[tri[2]] - v0);
      info.planes.push_back({n, n.normalized(), n.norm()});
    }
    geoms.push_back(std::move(info));
    GeometryInfo& stored = geoms.back();
    rtcSetGeometryUserData(g, &stored);
    if (stored.cull_back) rtcSetGeometryIntersectFilterFunction(g, CullBackFilter);
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(rtc.get(), g);
    rtcReleaseGeometry(g);
    if (id != geoms.size() - 1) error = "Embree geometry ids are not sequential";
  }

  // Ray query with the exact (double precision) distance to the triangle that was hit.
  bool Intersect(const Vec3d& o, const Vec3d& d, double tnear, double tfar, SurfaceHit* hit,
                 const GeometryInfo** info_out) const;
  void Finish(unsigned geom_id, unsigned prim_id, float tfar, const Vec3d& o, const Vec3d& d,
              SurfaceHit* hit) const;
  bool Occluded(const Vec3d& o, const Vec3d& d, double tfar) const;
  // Traces the rays of `batch` (any number): hits in Embree packets of 8 consecutive rays and,
  // when `shade`, the colours, with the shadow rays of each light that still need tracing
  // gathered into full packets (a packet costs about the same however few rays it carries).
  void TraceBatch(RayBatch& batch, const RenderOptions& opt, bool shade) const;
  Vec3d Albedo(const GeometryInfo& info, const SurfaceHit& hit, const Vec3d& dir,
               double footprint) const;
  // What a glass surface passes on: the ray refracted in, through the object to its far side,
  // refracted out (or reflected back when the angle is beyond the critical one), and shaded
  // where it lands (no further bounce).
  Vec3d Transmitted(const Vec3d& dir, const SurfaceHit& hit, const scene::Material& m,
                    const RenderOptions& opt, double footprint) const;
  Vec3d Shade(const Vec3d& dir, const SurfaceHit& hit, const GeometryInfo& info, bool allow_mirror,
              const RenderOptions& opt, double footprint) const;
};

bool SceneRenderer::Impl::Intersect(const Vec3d& o, const Vec3d& d, double tnear, double tfar,
                                    SurfaceHit* hit, const GeometryInfo** info_out) const {
  RTCIntersectContext ctx{};
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh = raytrace::MakeRayHit(o, d, tnear, tfar);
  rtcIntersect1(rtc.get(), &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  Finish(rh.hit.geomID, rh.hit.primID, rh.ray.tfar, o, d, hit);
  *info_out = &geoms[rh.hit.geomID];
  return true;
}

void SceneRenderer::Impl::Finish(unsigned geom_id, unsigned prim_id, float tfar, const Vec3d& o,
                                 const Vec3d& d, SurfaceHit* hit) const {
  const GeometryInfo& info = geoms[geom_id];
  const Vec3d& v0 = info.verts[info.tris[prim_id][0]];
  const GeometryInfo::Plane& plane = info.planes[prim_id];
  double t = tfar;
  const double denom = plane.n.dot(d);
  // Float ray casting finds the triangle; the distance comes from the double-precision plane.
  if (std::abs(denom) > 1e-12 * plane.norm) t = plane.n.dot(v0 - o) / denom;
  hit->id = info.id;
  hit->distance = t;
  hit->point = o + t * d;
  Vec3d n = plane.unit;
  if (info.smooth) {
    // Shading normal of the true round shape, not of the facet that was hit.
    const Vec3d local = info.T_object_world * hit->point;
    const Vec3d facet = info.T_object_world.rotate(n);
    Vec3d nl = facet;
    if (info.uv == UvMode::kSphere) {
      nl = local;
    } else if (std::abs(facet.z()) < 0.5) {
      nl = Vec3d(local.x(), local.y(), 0);  // cylinder side; the caps keep the facet normal
    }
    n = info.T_object_world.inverse().rotate(nl.normalized());
  }
  if (n.dot(d) > 0) n = -n;
  hit->normal = n;
  // Surface coordinates for the texture.
  switch (info.uv) {
    case UvMode::kPlane: {
      const Vec3d r = hit->point - info.origin;
      hit->uv = Vec2d(r.dot(info.axis_u), r.dot(info.axis_v));
      break;
    }
    case UvMode::kObjectLocal: {
      // Project along the dominant axis of the object-frame normal.
      const Vec3d p = info.T_object_world * hit->point;
      const Vec3d ln = info.T_object_world.rotate(n).cwiseAbs();
      if (ln.z() >= ln.x() && ln.z() >= ln.y()) {
        hit->uv = Vec2d(p.x(), p.y());
      } else if (ln.x() >= ln.y()) {
        hit->uv = Vec2d(p.y(), p.z());
      } else {
        hit->uv = Vec2d(p.x(), p.z());
      }
      break;
    }
    case UvMode::kCylinder: {
      const Vec3d p = info.T_object_world * hit->point;
      const double r = std::hypot(p.x(), p.y());
      const Vec3d ln = info.T_object_world.rotate(n);
      hit->uv =
          std::abs(ln.z()) > 0.5 ? Vec2d(p.x(), p.y()) : Vec2d(std::atan2(p.y(), p.x()) * r, p.z());
      break;
    }
    case UvMode::kSphere: {
      const Vec3d p = info.T_object_world * hit->point;
      const double r = p.norm();
      hit->uv =
          Vec2d(std::atan2(p.y(), p.x()) * r, std::asin(std::clamp(p.z() / r, -1.0, 1.0)) * r);
      break;
    }
    case UvMode::kTag: {
      const Vec3d p = info.T_object_world * hit->point;
      hit->uv = Vec2d(p.x(), p.y());
      break;
    }
  }
}

bool SceneRenderer::Impl::ProvenOccluded(const LightInfo& light, int room, const Vec3d& p) const {
  if (room < 0 || static_cast<std::size_t>(room) >= light.blockers.size()) return false;
  const double m = proof_margin;
  const auto& candidates = light.blockers[static_cast<std::size_t>(room)];
  if (candidates.empty()) return false;
  const Vec3d to = light.position - p;
  for (const LightInfo::Blocker& b : candidates) {
    const double rx = p.x() - b.ox, ry = p.y() - b.oy;
    const double side = rx * b.fx + ry * b.fy;
    if (side <= m) continue;  // not clearly on the room's side of this wall
    // Where the segment crosses the wall's plane, along the wall and up.
    const double f = side / (side - b.light_side);
    const double sx = rx * b.ux + ry * b.uy + f * (to.x() * b.ux + to.y() * b.uy);
    const double z = p.z() + f * to.z();
    for (const auto& r : b.rects) {
      if (!(sx > r.s_lo && sx < r.s_hi && z > r.z_lo && z < r.z_hi)) continue;
      const double cross = (sx - r.s0) * r.dz - (z - r.z0) * r.ds;
      if (std::abs(cross) > r.limit) return true;
    }
  }
  return false;
}

bool SceneRenderer::Impl::Occluded(const Vec3d& o, const Vec3d& d, double tfar) const {
  RTCIntersectContext ctx{};
  rtcInitIntersectContext(&ctx);
  RTCRay ray{};
  ray.org_x = static_cast<float>(o.x());
  ray.org_y = static_cast<float>(o.y());
  ray.org_z = static_cast<float>(o.z());
  ray.dir_x = static_cast<float>(d.x());
  ray.dir_y = static_cast<float>(d.y());
  ray.dir_z = static_cast<float>(d.z());
  ray.tnear = 0;
  ray.tfar = static_cast<float>(tfar);
  ray.time = 0;
  ray.mask = 0xffffffffu;
  ray.id = 0;
  ray.flags = 0;
  rtcOccluded1(rtc.get(), &ctx, &ray);
  return ray.tfar < 0;  // Embree sets tfar to -inf on a hit
}

Vec3d SceneRenderer::Impl::Albedo(const GeometryInfo& info, const SurfaceHit& hit, const Vec3d& dir,
                                  double footprint) const {
  if (info.tag >= 0) {
    // The printed face is the tag frame's +z side; the back is plain card.
    const Vec3d facing = info.T_object_world.inverse().rotate(Vec3d::UnitZ());
    if (facing.dot(dir) > 0) return Vec3d::Constant(kTagBack);
    const bool white =
        tags[static_cast<std::size_t>(info.tag)].WhiteAt(info.tag_size, hit.uv.x(), hit.uv.y());
    return Vec3d::Constant(white ? kTagWhite : kTagBlack);
  }
  return MaterialAlbedo(scene.materials[static_cast<std::size_t>(info.material)], hit.uv.x(),
                        hit.uv.y(), footprint);
}

namespace {

// Irradiance times cosine from one light at a hit, before visibility (E * n.l, Blinn-Phong's
// highlight is E * strength * (n.h)^exponent). False when the light cannot reach the lit side.
bool LightTerm(const LightInfo& l, const SurfaceHit& hit, Vec3d* to, double* dist, Vec3d* term) {
  *to = l.position - hit.point;
  const double dist2 = to->squaredNorm();
  if (!(dist2 > 0)) return false;
  *dist = std::sqrt(dist2);
  *to /= *dist;
  const double ndl = hit.normal.dot(*to);
  if (ndl <= 0) return false;
  double emit = 1.0;
  if (l.area) {
    emit = -l.normal.dot(*to);  // cosine at the emitter; it shines to its normal side only
    if (emit <= 0) return false;
  }
  const Vec3d e = l.power * (emit / dist2);
  *term = e * ndl;
  return true;
}

double Highlight(const SurfaceHit& hit, const Vec3d& to, const Vec3d& dir,
                 const scene::Material* m) {
  if (m == nullptr || m->specular.strength <= 0) return 0.0;
  const Vec3d h = (to - dir).normalized();
  const double nh = std::max(0.0, hit.normal.dot(h));
  return m->specular.strength * std::pow(nh, m->specular.exponent);
}

}  // namespace

Vec3d SceneRenderer::Impl::Shade(const Vec3d& dir, const SurfaceHit& hit, const GeometryInfo& info,
                                 bool allow_mirror, const RenderOptions& opt,
                                 double footprint) const {
  const Vec3d albedo = Albedo(info, hit, dir, footprint);
  const scene::Material* m =
      info.material >= 0 ? &scene.materials[static_cast<std::size_t>(info.material)] : nullptr;
  const Vec3d p_off = hit.point + kRayEpsilon * hit.normal;
  Vec3d c = albedo.cwiseProduct(ambient);
  for (const LightInfo& l : lights) {
    Vec3d to, term;
    double dist = 0;
    if (!LightTerm(l, hit, &to, &dist, &term)) continue;
    if (opt.shadows &&
        (ProvenOccluded(l, info.room, p_off) || Occluded(p_off, to, dist - 2 * kRayEpsilon)))
      continue;
    const double ndl = hit.normal.dot(to);
    c += albedo.cwiseProduct(term) + term * (Highlight(hit, to, dir, m) / ndl);
  }
  if (allow_mirror && m != nullptr && m->mirror > 0) {
    const Vec3d r = dir - 2 * dir.dot(hit.normal) * hit.normal;
    SurfaceHit h2;
    const GeometryInfo* i2 = nullptr;
    Vec3d reflected = Vec3d::Zero();
    if (Intersect(p_off, r, 0.0, INFINITY, &h2, &i2)) {
      reflected = Shade(r, h2, *i2, false, opt, footprint * (1 + h2.distance / hit.distance));
    }
    c = (1 - m->mirror) * c + m->mirror * reflected;
  }
  if (allow_mirror && m != nullptr && m->transparency > 0)
    c = (1 - m->transparency) * c + m->transparency * Transmitted(dir, hit, *m, opt, footprint);
  return c;
}

namespace {

// Snell's law for a unit ray d onto a surface whose unit normal n faces it, eta = n1 / n2;
// false on total internal reflection.
bool Refract(const Vec3d& d, const Vec3d& n, double eta, Vec3d* t) {
  const double cosi = -d.dot(n);
  const double k = 1 - eta * eta * (1 - cosi * cosi);
  if (k < 0) return false;
  *t = (eta * d + (eta * cosi - std::sqrt(k)) * n).normalized();
  return true;
}

}  // namespace

Vec3d SceneRenderer::Impl::Transmitted(const Vec3d& dir, const SurfaceHit& hit,
                                       const scene::Material& m, const RenderOptions& opt,
                                       double footprint) const {
  Vec3d in;
  if (!Refract(dir, hit.normal, 1 / m.ior, &in)) return Vec3d::Zero();
  SurfaceHit far;
  const GeometryInfo* fi = nullptr;
  Vec3d p = hit.point - kRayEpsilon * hit.normal, d = in;
  // The far side of the object (an open mesh has none: the ray goes on as it is).
  if (Intersect(p, d, 0.0, INFINITY, &far, &fi) && fi->material >= 0 &&
      &scene.materials[static_cast<std::size_t>(fi->material)] == &m) {
    Vec3d out;
    if (!Refract(d, far.normal, m.ior, &out)) out = d - 2 * d.dot(far.normal) * far.normal;
    p = far.point + kRayEpsilon * (out.dot(far.normal) < 0 ? -far.normal : far.normal);
    d = out;
  }
  SurfaceHit h2;
  const GeometryInfo* i2 = nullptr;
  if (!Intersect(p, d, 0.0, INFINITY, &h2, &i2)) return Vec3d::Zero();
  return Shade(d, h2, *i2, false, opt, footprint * (1 + h2.distance / hit.distance));
}

namespace {

// The width of surface one pixel covers: distance times the pixel's angle, stretched on oblique
// surfaces (capped, so grazing walls are not blurred to their mean).
double Footprint(const SurfaceHit& hit, const Vec3d& dir, double spread) {
  return hit.distance * spread / std::max(0.3, std::abs(hit.normal.dot(dir)));
}

}  // namespace

void SceneRenderer::Impl::TraceBatch(RayBatch& b, const RenderOptions& opt, bool shade) const {
  const int count = b.count;
  // Primary rays: packets of 8 consecutive rays.
  for (int p0 = 0; p0 < count; p0 += 8) {
    const int n = std::min(8, count - p0);
    alignas(32) int mask[8];
    // Every lane of every field Embree reads is set below (zeroing ~700 bytes per packet would
    // only cost time).
    alignas(32) RTCRayHit8 rh;  // NOLINT(cppcoreguidelines-pro-type-member-init)
    bool any = false;
    for (int k = 0; k < 8; ++k) {
      const int i = p0 + k;
      const bool on = k < n && b.valid[static_cast<std::size_t>(i)] != 0;
      mask[k] = on ? -1 : 0;
      any |= on;
      const Vec3d& oi = on ? b.o[static_cast<std::size_t>(i)] : Vec3d::Zero();
      const Vec3d di = on ? b.d[static_cast<std::size_t>(i)] : Vec3d::UnitZ();
      rh.ray.org_x[k] = static_cast<float>(oi.x());
      rh.ray.org_y[k] = static_cast<float>(oi.y());
      rh.ray.org_z[k] = static_cast<float>(oi.z());
      rh.ray.dir_x[k] = static_cast<float>(di.x());
      rh.ray.dir_y[k] = static_cast<float>(di.y());
      rh.ray.dir_z[k] = static_cast<float>(di.z());
      rh.ray.tnear[k] = 0;
      rh.ray.tfar[k] = INFINITY;
      rh.ray.time[k] = 0;
      rh.ray.mask[k] = 0xffffffffu;
      rh.ray.id[k] = static_cast<unsigned>(k);
      rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    for (int k = 0; k < n; ++k) {
      const auto i = static_cast<std::size_t>(p0 + k);
      b.hit[i] = 0;
      if (shade) b.color[i] = Vec3d::Zero();
    }
    if (!any) continue;
    RTCIntersectContext ctx{};
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcIntersect8(mask, rtc.get(), &ctx, &rh);
    for (int k = 0; k < n; ++k) {
      if (mask[k] == 0 || rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
      const auto i = static_cast<std::size_t>(p0 + k);
      Finish(rh.hit.geomID[k], rh.hit.primID[k], rh.ray.tfar[k], b.o[i], b.d[i], &b.hits[i]);
      b.info[i] = &geoms[rh.hit.geomID[k]];
      b.hit[i] = 1;
    }
  }
  if (!shade) return;
  // Local shading.
  for (int r = 0; r < count; ++r) {
    const auto i = static_cast<std::size_t>(r);
    if (b.hit[i] == 0) continue;
    const GeometryInfo& info = *b.info[i];
    b.albedo[i] = Albedo(info, b.hits[i], b.d[i], Footprint(b.hits[i], b.d[i], b.spread[i]));
    b.mat[i] =
        info.material >= 0 ? &scene.materials[static_cast<std::size_t>(info.material)] : nullptr;
    b.color[i] = b.albedo[i].cwiseProduct(ambient);
  }
  // Each light in turn (the order of the sums is that of the lights): the rays whose shadow ray
  // is not settled without tracing go out in full packets.
  for (const LightInfo& l : lights) {
    auto add = [&](std::size_t i, const Vec3d& to, const Vec3d& term) {
      const double ndl = b.hits[i].normal.dot(to);
      b.color[i] += b.albedo[i].cwiseProduct(term) +
                    term * (Highlight(b.hits[i], to, b.d[i], b.mat[i]) / ndl);
    };
    int queries = 0;
    for (int r = 0; r < count; ++r) {
      const auto i = static_cast<std::size_t>(r);
      if (b.hit[i] == 0) continue;
      Vec3d to, term;
      double dist = 0;
      if (!LightTerm(l, b.hits[i], &to, &dist, &term)) continue;
      if (!opt.shadows) {
        add(i, to, term);
        continue;
      }
      const Vec3d p = b.hits[i].point + kRayEpsilon * b.hits[i].normal;
      if (ProvenOccluded(l, b.info[i]->room, p)) continue;
      const auto q = static_cast<std::size_t>(queries++);
      b.q_ray[q] = r;
      b.q_org[q] = p;
      b.q_to[q] = to;
      b.q_term[q] = term;
      b.q_dist[q] = dist;
    }
    for (int q0 = 0; q0 < queries; q0 += 8) {
      const int n = std::min(8, queries - q0);
      alignas(32) int smask[8];
      alignas(32) RTCRay8 sr;  // NOLINT(cppcoreguidelines-pro-type-member-init): set below
      for (int k = 0; k < 8; ++k) {
        const bool on = k < n;
        const auto q = static_cast<std::size_t>(q0 + (on ? k : 0));
        smask[k] = on ? -1 : 0;
        const Vec3d& p = b.q_org[q];
        const Vec3d& dir = b.q_to[q];
        sr.org_x[k] = static_cast<float>(p.x());
        sr.org_y[k] = static_cast<float>(p.y());
        sr.org_z[k] = static_cast<float>(p.z());
        sr.dir_x[k] = static_cast<float>(dir.x());
        sr.dir_y[k] = static_cast<float>(dir.y());
        sr.dir_z[k] = static_cast<float>(dir.z());
        sr.tnear[k] = 0;
        sr.tfar[k] = on ? static_cast<float>(b.q_dist[q] - 2 * kRayEpsilon) : 0.0f;
        sr.time[k] = 0;
        sr.mask[k] = 0xffffffffu;
        sr.id[k] = static_cast<unsigned>(k);
        sr.flags[k] = 0;
      }
      RTCIntersectContext sctx{};
      rtcInitIntersectContext(&sctx);
      sctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // neighbouring points, one light
      rtcOccluded8(smask, rtc.get(), &sctx, &sr);
      for (int k = 0; k < n; ++k) {
        if (sr.tfar[k] < 0) continue;  // Embree sets tfar to -inf on a hit
        const auto q = static_cast<std::size_t>(q0 + k);
        add(static_cast<std::size_t>(b.q_ray[q]), b.q_to[q], b.q_term[q]);
      }
    }
  }
  // One mirror bounce.
  for (int r = 0; r < count; ++r) {
    const auto i = static_cast<std::size_t>(r);
    if (b.hit[i] == 0 || !opt.mirror_bounce || b.mat[i] == nullptr || b.mat[i]->mirror <= 0)
      continue;
    const Vec3d& n = b.hits[i].normal;
    const Vec3d& d = b.d[i];
    const Vec3d refl = d - 2 * d.dot(n) * n;
    SurfaceHit h2;
    const GeometryInfo* i2 = nullptr;
    Vec3d reflected = Vec3d::Zero();
    if (Intersect(b.hits[i].point + kRayEpsilon * n, refl, 0.0, INFINITY, &h2, &i2)) {
      reflected =
          Shade(refl, h2, *i2, false, opt, b.spread[i] * (b.hits[i].distance + h2.distance));
    }
    b.color[i] = (1 - b.mat[i]->mirror) * b.color[i] + b.mat[i]->mirror * reflected;
  }
  // Glass.
  for (int r = 0; r < count; ++r) {
    const auto i = static_cast<std::size_t>(r);
    if (b.hit[i] == 0 || !opt.mirror_bounce || b.mat[i] == nullptr || b.mat[i]->transparency <= 0)
      continue;
    const double tr = b.mat[i]->transparency;
    b.color[i] = (1 - tr) * b.color[i] + tr * Transmitted(b.d[i], b.hits[i], *b.mat[i], opt,
                                                          b.spread[i] * b.hits[i].distance);
  }
}

std::shared_ptr<const RayTable> SceneRenderer::Impl::Rays(const camera::CameraModel& camera,
                                                          int threads) const {
  {
    std::lock_guard<std::mutex> lock(tables_mutex);
    for (auto it = tables.begin(); it != tables.end(); ++it) {
      if (!(*it)->Matches(camera)) continue;
      tables.splice(tables.begin(), tables, it);
      return tables.front();
    }
  }
  const auto pixels =
      static_cast<std::size_t>(camera.width()) * static_cast<std::size_t>(camera.height());
  if (pixels > kRayTablePixels / 2) return nullptr;
  // Built outside the lock; two threads asking for the same new camera both build it, and the
  // tables are equal.
  auto t = std::make_shared<RayTable>();
  t->model = camera.ModelName();
  t->width = camera.width();
  t->height = camera.height();
  const auto p = camera.Parameters();
  t->params.assign(p.begin(), p.end());
  t->central = camera.IsCentral();
  const auto n = static_cast<std::size_t>(t->width) * static_cast<std::size_t>(t->height);
  t->dirs.assign(n, Vec3d::Zero());
  t->valid.assign(n, 0);
  if (!t->central) t->origins.assign(n, Vec3d::Zero());
  ParallelRows<int>(t->height, std::clamp(threads, 1, t->height), 16, [&](int y, int&) {
    for (int x = 0; x < t->width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(t->width) +
                            static_cast<std::size_t>(x);
      camera::Ray ray;
      if (!camera.Unproject(Vec2d(x, y), &ray)) continue;
      t->valid[i] = 1;
      t->dirs[i] = ray.direction;
      if (!t->central) t->origins[i] = ray.origin;
    }
  });
  std::lock_guard<std::mutex> lock(tables_mutex);
  tables.push_front(t);
  std::size_t total = 0;
  for (auto it = tables.begin(); it != tables.end(); ++it) {
    total += (*it)->dirs.size();
    if (total > kRayTablePixels) {
      tables.erase(it, tables.end());
      break;
    }
  }
  return t;
}

// ------------------------------------------------------------------ scene compilation

namespace {

struct Builder {
  SceneRenderer::Impl& impl;
  const scene::Scene& s;
  std::map<std::string, int> material_index;

  Result<int> Material(const std::string& name, const std::string& field) const {
    const auto it = material_index.find(name);
    if (it == material_index.end()) {
      return InvalidArgument((s.file.empty() ? std::string("scene") : s.file) + ": " + field +
                             ": unknown material '" + name + "'");
    }
    return it->second;
  }

  // The first room whose floor polygon (even-odd rule) and height range hold p; -1 for none.
  int RoomAt(const Vec3d& p) const {
    for (std::size_t r = 0; r < s.rooms.size(); ++r) {
      const auto& poly = s.rooms[r].floor;
      if (p.z() < 0 || p.z() > s.rooms[r].wall_height) continue;
      bool inside = false;
      for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
        const Vec2d& a = poly[i];
        const Vec2d& b = poly[j];
        if ((a.y() > p.y()) != (b.y() > p.y()) &&
            p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
          inside = !inside;
      }
      if (inside) return static_cast<int>(r);
    }
    return -1;
  }

  static void Quad(GeometryInfo& g, const Vec3d& a, const Vec3d& b, const Vec3d& c,
                   const Vec3d& d) {
    const auto base = static_cast<unsigned>(g.verts.size());
    g.verts.insert(g.verts.end(), {a, b, c, d});
    g.tris.push_back({base, base + 1, base + 2});
    g.tris.push_back({base, base + 2, base + 3});
  }

  Status Walls() {
    const std::vector<scene::DoorwayOpening> openings = scene::DoorwayOpenings(s);
    for (std::size_t r = 0; r < s.rooms.size(); ++r) {
      const auto& room = s.rooms[r];
      SOI_ASSIGN_OR_RETURN(
          int mat, Material(room.wall_material, "rooms[" + std::to_string(r) + "].walls.material"));
      const std::size_t n = room.floor.size();
      const double H = room.wall_height;
      for (std::size_t i = 0; i < n; ++i) {
        const Vec2d a = room.floor[i], b = room.floor[(i + 1) % n];
        const double len = (b - a).norm();
        if (len <= scene::kFloorEps) continue;
        const Vec2d u = (b - a) / len;
        // Openings on this edge's line (any room's doorway opens every wall on its line).
        struct Cut {
          double s0, s1, h;
        };
        std::vector<Cut> cuts;
        auto off_line = [&](const Vec2d& p) {
          return std::abs((p - a).x() * u.y() - (p - a).y() * u.x()) > 1e-6;
        };
        for (const auto& o : openings) {
          if (off_line(o.a) || off_line(o.b)) continue;
          double s0 = (o.a - a).dot(u), s1 = (o.b - a).dot(u);
          if (s0 > s1) std::swap(s0, s1);
          s0 = std::max(s0, 0.0);
          s1 = std::min(s1, len);
          if (s1 > s0) cuts.push_back({s0, s1, std::min(o.height, H)});
        }
        std::sort(cuts.begin(), cuts.end(), [](const Cut& x, const Cut& y) { return x.s0 < y.s0; });
        GeometryInfo g;
        g.id = SurfaceId::Wall(static_cast<std::uint32_t>(r), static_cast<std::uint32_t>(i));
        g.room = static_cast<int>(r);
        g.material = mat;
        g.uv = UvMode::kPlane;
        g.origin = Vec3d(a.x(), a.y(), 0);
        g.axis_u = Vec3d(u.x(), u.y(), 0);
        g.axis_v = Vec3d::UnitZ();
        g.cull_back = true;
        g.front = Vec3d(-u.y(), u.x(), 0);  // counter-clockwise floor: the room is on the left
        auto at = [&](double sv, double z) {
          return Vec3d(a.x() + u.x() * sv, a.y() + u.y() * sv, z);
        };
        auto rect = [&](double s0, double s1, double z0, double z1) {
          if (s1 - s0 > 1e-9 && z1 - z0 > 1e-9) {
            Quad(g, at(s0, z0), at(s1, z0), at(s1, z1), at(s0, z1));
            g.rects.push_back({s0, s1, z0, z1, std::hypot(s1 - s0, z1 - z0)});
          }
        };
        double done = 0;
        for (const auto& c : cuts) {
          if (c.s1 <= done) continue;
          const double c0 = std::max(c.s0, done);
          rect(done, c0, 0, H);
          rect(c0, c.s1, c.h, H);  // the lintel above the opening
          done = c.s1;
        }
        rect(done, len, 0, H);
        if (!g.tris.empty()) impl.AddMesh(std::move(g));
      }
    }
    return Status::Ok();
  }

  Status FloorsAndCeilings() {
    for (std::size_t r = 0; r < s.rooms.size(); ++r) {
      const auto& room = s.rooms[r];
      const std::string path = "rooms[" + std::to_string(r) + "]";
      SOI_ASSIGN_OR_RETURN(int floor_mat, Material(room.floor_material, path + ".floor_material"));
      SOI_ASSIGN_OR_RETURN(int ceil_mat,
                           Material(room.ceiling_material, path + ".ceiling_material"));
      const auto tris = scene::TriangulatePolygon(room.floor);
      if (tris.empty()) return InvalidArgument(path + ".floor: the polygon cannot be triangulated");
      for (int pass = 0; pass < 2; ++pass) {
        GeometryInfo g;
        const bool ceiling = pass == 1;
        g.id = {ceiling ? SurfaceKind::kCeiling : SurfaceKind::kFloor,
                static_cast<std::uint32_t>(r)};
        g.material = ceiling ? ceil_mat : floor_mat;
        g.room = static_cast<int>(r);
        g.uv = UvMode::kPlane;
        const double z = ceiling ? room.wall_height : 0.0;
        for (const auto& p : room.floor) g.verts.emplace_back(p.x(), p.y(), z);
        for (const auto& t : tris) {
          const auto i0 = static_cast<unsigned>(t[0]), i1 = static_cast<unsigned>(t[1]),
                     i2 = static_cast<unsigned>(t[2]);
          g.tris.push_back(ceiling ? std::array<unsigned, 3>{i0, i2, i1}
                                   : std::array<unsigned, 3>{i0, i1, i2});
        }
        impl.AddMesh(std::move(g));
      }
    }
    return Status::Ok();
  }

  Status Objects() {
    for (std::size_t k = 0; k < s.objects.size(); ++k) {
      const scene::Object& o = s.objects[k];
      SOI_ASSIGN_OR_RETURN(int mat,
                           Material(o.material, "objects[" + std::to_string(k) + "].material"));
      GeometryInfo g;
      g.id = {SurfaceKind::kObject, static_cast<std::uint32_t>(k)};
      g.room = RoomAt(o.pose.translation());
      g.material = mat;
      g.T_object_world = o.pose.inverse();
      // The one tessellation of the shapes (scene::ObjectMeshLocal); uv and smoothing by shape.
      Result<scene::TriangleMesh> mesh = scene::ObjectMeshLocal(o);
      if (!mesh.ok()) return mesh.status().WithContext("objects[" + std::to_string(k) + "]");
      g.uv = o.shape == scene::Shape::kCylinder ? UvMode::kCylinder
             : o.shape == scene::Shape::kSphere ? UvMode::kSphere
                                                : UvMode::kObjectLocal;
      g.smooth = o.shape == scene::Shape::kCylinder || o.shape == scene::Shape::kSphere;
      const std::vector<Vec3d>& local = mesh->vertices;
      for (const auto& t : mesh->faces) {
        g.tris.push_back({static_cast<unsigned>(t[0]), static_cast<unsigned>(t[1]),
                          static_cast<unsigned>(t[2])});
      }
      for (const auto& p : local) g.verts.push_back(o.pose * p);
      impl.AddMesh(std::move(g));
    }
    return Status::Ok();
  }

  Status Fiducials() {
    for (std::size_t k = 0; k < s.fiducials.size(); ++k) {
      const scene::Fiducial& f = s.fiducials[k];
      auto pattern = MakeTagPattern(f.family, f.id);
      if (!pattern.ok())
        return pattern.status().WithContext("fiducials[" + std::to_string(k) + "]");
      GeometryInfo g;
      g.id = {SurfaceKind::kFiducial, static_cast<std::uint32_t>(k)};
      g.room = RoomAt(f.pose * Vec3d(0, 0, 0.01));  // just in front of its face
      g.uv = UvMode::kTag;
      g.tag = static_cast<int>(impl.tags.size());
      g.tag_size = f.size;
      g.T_object_world = f.pose.inverse();
      const double h = 0.5 * pattern->PrintedEdge(f.size);
      auto corner = [&](double x, double y) { return f.pose * Vec3d(x, y, kTagStandoff); };
      Quad(g, corner(-h, -h), corner(h, -h), corner(h, h), corner(-h, h));
      impl.tags.push_back(std::move(*pattern));
      impl.AddMesh(std::move(g));
    }
    return Status::Ok();
  }

  void Lights() {
    const auto& l = s.lighting;
    impl.ambient = l.ambient_color * l.ambient_intensity;
    for (const auto& src : l.lights) {
      LightInfo li;
      li.position = src.position;
      li.power = src.color * src.intensity;
      if (src.kind == scene::LightKind::kArea) {
        li.area = true;
        li.normal = src.normal.normalized();
        li.power *= src.size.x() * src.size.y();
      }
      impl.lights.push_back(li);
    }
    // Proof margin for skipped shadow rays: 1 mm, widened with the distance from the origin so
    // that it stays far above float rounding of the geometry and the rays.
    double extent = 0;
    for (const auto& g : impl.geoms) {
      for (const auto& v : g.verts) extent = std::max(extent, v.cwiseAbs().maxCoeff());
    }
    for (const auto& li : impl.lights) {
      extent = std::max(extent, li.position.cwiseAbs().maxCoeff());
    }
    impl.proof_margin = 1e-3 + 1e-5 * extent;
    for (auto& li : impl.lights) {
      li.blockers.resize(s.rooms.size());
      for (const auto& g : impl.geoms) {
        if (g.id.kind != SurfaceKind::kWall || g.rects.empty() || g.room < 0) continue;
        const double side = (li.position - g.origin).dot(g.front);
        if (side < -impl.proof_margin) {
          LightInfo::Blocker b{g.origin.x(), g.origin.y(), g.front.x(), g.front.y(),
                               g.axis_u.x(), g.axis_u.y(), side,        {}};
          const double m = impl.proof_margin;
          for (const auto& r : g.rects) {
            b.rects.push_back({r[0] + m, r[1] - m, r[2] + m, r[3] - m, r[0], r[2], r[1] - r[0],
                               r[3] - r[2], m * r[4]});
          }
          li.blockers[static_cast<std::size_t>(g.room)].push_back(std::move(b));
        }
      }
    }
  }
};

void EmbreeError(void* user, RTCError code, const char* str) {
  auto* impl = static_cast<SceneRenderer::Impl*>(user);
  impl->error = "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (str ? str : "");
}

}  // namespace

SceneRenderer::SceneRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SceneRenderer::~SceneRenderer() = default;

Result<std::unique_ptr<SceneRenderer>> SceneRenderer::Create(const scene::Scene& scene) {
  auto impl = std::make_unique<Impl>();
  impl->scene = scene;
  SOI_ASSIGN_OR_RETURN(impl->device, raytrace::NewDevice(nullptr, "renderer"));
  rtcSetDeviceErrorFunction(impl->device.get(), EmbreeError, impl.get());
  SOI_ASSIGN_OR_RETURN(impl->rtc, raytrace::NewScene(impl->device.get(), "renderer"));
  rtcSetSceneBuildQuality(impl->rtc.get(), RTC_BUILD_QUALITY_HIGH);
  Builder b{*impl, impl->scene, {}};
  for (std::size_t i = 0; i < impl->scene.materials.size(); ++i) {
    b.material_index.emplace(impl->scene.materials[i].name, static_cast<int>(i));
  }
  SOI_RETURN_IF_ERROR(b.Walls());
  SOI_RETURN_IF_ERROR(b.FloorsAndCeilings());
  SOI_RETURN_IF_ERROR(b.Objects());
  SOI_RETURN_IF_ERROR(b.Fiducials());
  b.Lights();
  rtcCommitScene(impl->rtc.get());
  if (!impl->error.empty()) return Internal(impl->error);
  return std::unique_ptr<SceneRenderer>(new SceneRenderer(std::move(impl)));
}

const scene::Scene& SceneRenderer::scene() const {
  return impl_->scene;
}
std::size_t SceneRenderer::TriangleCount() const {
  return impl_->triangles;
}

bool SceneRenderer::Trace(const Vec3d& origin, const Vec3d& direction, SurfaceHit* hit) const {
  const GeometryInfo* info = nullptr;
  return impl_->Intersect(origin, direction.normalized(), 0.0, INFINITY, hit, &info);
}

Status SceneRenderer::Render(const camera::CameraModel& camera, const geom::SE3d& T_world_camera,
                             const RenderOptions& opt, RenderedFrame* frame) const {
  SOI_RETURN_IF_ERROR(opt.Validate());
  const int w = camera.width(), h = camera.height();
  if (w <= 0 || h <= 0) return InvalidArgument("camera image size must be positive");
  SOI_RETURN_IF_ERROR(frame->rgb.Reset(w, h, image::PixelFormat::kRgb8));
  SOI_RETURN_IF_ERROR(frame->depth.Reset(w, h, image::PixelFormat::kGray32F));
  frame->ids.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);

  const Impl& impl = *impl_;
  const SrgbTable& srgb = Srgb();
  const Eigen::Matrix3d R = T_world_camera.rotationMatrix();
  const Vec3d& t = T_world_camera.translation();
  const int spp = opt.samples_per_pixel;
  const int grid = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(spp))));
  const double exposure = opt.gain * opt.shutter;
  const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
  const double inv_r2 = 1.0 / (0.25 * std::min(w, h) * std::min(w, h));

  int threads =
      opt.threads > 0 ? opt.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, h);
  const std::shared_ptr<const RayTable> table = impl.Rays(camera, threads);

  auto world_ray = [&](const Vec2d& px, Vec3d* o, Vec3d* d) {
    camera::Ray ray;
    if (!camera.Unproject(px, &ray)) return false;
    *o = R * ray.origin + t;
    *d = (R * ray.direction).normalized();
    return true;
  };
  // The pixel centre's ray from the table: the same values Unproject gives.
  const Vec3d zero = Vec3d::Zero();
  auto centre_ray = [&](int x, int y, Vec3d* o, Vec3d* d) {
    if (table == nullptr) return world_ray(Vec2d(x, y), o, d);
    const std::size_t i =
        static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
    if (table->valid[i] == 0) return false;
    *o = R * (table->central ? zero : table->origins[i]) + t;
    *d = (R * table->dirs[i]).normalized();
    return true;
  };

  // Exposure, vignetting, sensor noise and encoding of one pixel's linear colour.
  auto develop = [&](int x, int y, std::uint64_t pixel, Vec3d c, std::uint8_t* out) {
    c *= exposure;
    if (opt.vignetting > 0) {
      const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) * inv_r2;
      c *= std::max(0.0, 1.0 - opt.vignetting * r2);
    }
    for (int k = 0; k < 3; ++k) {
      double v = std::clamp(c[k], 0.0, 1.0);
      if (opt.read_noise > 0 || opt.shot_noise > 0) {
        const double sigma = std::sqrt(opt.read_noise * opt.read_noise + opt.shot_noise * v);
        v += sigma * Gaussian(opt.seed, pixel, static_cast<std::uint64_t>(16 + k));
      }
      out[k] = srgb(v);
    }
  };

  // A row at a time: the pixel-centre rays of the row are one batch (packets of 8 neighbouring
  // pixels); with several samples per pixel, the samples of a run of pixels are another, each
  // pixel's samples in packets of their own (padded to a multiple of 8).
  const int slots = spp == 1 ? 1 : (spp + 7) / 8 * 8;
  const int run = spp == 1 ? w : std::max(1, 2048 / slots);
  struct RowState {
    RayBatch centre, samples;
  };
  auto render_row = [&](int y, RowState& st) {
    std::uint8_t* rgb = frame->rgb.row(y);
    float* depth = frame->depth.row_as<float>(y);
    std::uint32_t* ids =
        frame->ids.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    RayBatch& c = st.centre;
    c.Resize(w);
    for (int x = 0; x < w; ++x) {
      const auto i = static_cast<std::size_t>(x);
      c.valid[i] = centre_ray(x, y, &c.o[i], &c.d[i]) ? 1 : 0;
    }
    // A pixel's angle from its neighbour in its run of 8 (0, no texture filtering, without one).
    for (int x0 = 0; x0 < w; x0 += 8) {
      const int n = std::min(8, w - x0);
      for (int k = 0; k < n; ++k) {
        const int j = k + 1 < n ? k + 1 : k - 1;
        const auto i = static_cast<std::size_t>(x0 + k);
        const auto ij = static_cast<std::size_t>(x0 + j);
        c.spread[i] =
            j >= 0 && c.valid[i] != 0 && c.valid[ij] != 0 ? (c.d[i] - c.d[ij]).norm() : 0.0;
      }
    }
    impl.TraceBatch(c, opt, opt.shade && spp == 1);
    for (int x = 0; x < w; ++x) {
      const auto i = static_cast<std::size_t>(x);
      depth[x] = c.hit[i] != 0 ? static_cast<float>(c.hits[i].distance) : 0.0f;
      ids[x] = c.hit[i] != 0 ? c.hits[i].id.Packed() : 0u;
      std::uint8_t* pix = rgb + std::ptrdiff_t{3} * x;
      pix[0] = pix[1] = pix[2] = 0;
    }
    if (!opt.shade) return;
    const auto row_pixel = static_cast<std::uint64_t>(y) * static_cast<std::uint64_t>(w);
    if (spp == 1) {
      for (int x = 0; x < w; ++x) {
        const auto i = static_cast<std::size_t>(x);
        if (c.valid[i] == 0) continue;  // outside the camera's valid region: black
        develop(x, y, row_pixel + i, c.color[i], rgb + std::ptrdiff_t{3} * x);
      }
      return;
    }
    RayBatch& sb = st.samples;
    for (int x0 = 0; x0 < w; x0 += run) {
      const int n = std::min(run, w - x0);
      sb.Resize(n * slots);
      for (int k = 0; k < n; ++k) {
        const int x = x0 + k;
        const auto pixel = row_pixel + static_cast<std::uint64_t>(x);
        for (int s = 0; s < slots; ++s) {
          const auto j = static_cast<std::size_t>(k * slots + s);
          sb.valid[j] = 0;
          if (c.valid[static_cast<std::size_t>(x)] == 0 || s >= spp) continue;
          double jx = Uniform(opt.seed, pixel, static_cast<std::uint64_t>(s), 0);
          double jy = Uniform(opt.seed, pixel, static_cast<std::uint64_t>(s), 1);
          if (opt.stratified) {
            jx = ((s % grid) + jx) / grid;
            jy = ((s / grid) + jy) / grid;
          }
          sb.valid[j] = world_ray(Vec2d(x + jx - 0.5, y + jy - 0.5), &sb.o[j], &sb.d[j]) ? 1 : 0;
          sb.spread[j] = c.spread[static_cast<std::size_t>(x)] / grid;
        }
      }
      impl.TraceBatch(sb, opt, true);
      for (int k = 0; k < n; ++k) {
        const int x = x0 + k;
        if (c.valid[static_cast<std::size_t>(x)] == 0) continue;  // black
        Vec3d sum = Vec3d::Zero();
        for (int s = 0; s < spp; ++s) sum += sb.color[static_cast<std::size_t>(k * slots + s)];
        sum /= spp;
        develop(x, y, row_pixel + static_cast<std::uint64_t>(x), sum, rgb + std::ptrdiff_t{3} * x);
      }
    }
  };

  ParallelRows<RowState>(h, threads, 4, render_row);
  return Status::Ok();
}

}  // namespace soi::sim
