#include "soi/host/render/proxy_warp.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "warp_kernel.hpp"

namespace soi::render {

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
  if (!(max_interpolation_error_px >= 0) || !std::isfinite(max_interpolation_error_px)) {
    return InvalidArgument("warp options: max_interpolation_error_px must be finite and >= 0");
  }
  if (!proxy_offset.translation().allFinite() || !proxy_offset.rotation().coeffs().allFinite()) {
    return InvalidArgument("warp options: proxy_offset is not finite");
  }
  return Status::Ok();
}

namespace detail {

namespace {

inline bool IsPoint(const Eigen::Vector3f& p) {
  return p.x() == p.x();
}

// A target pixel's world ray (from the table when there is one); false for none.
inline bool WorldRay(const View& target, const RayTable* rays, const Eigen::Matrix3f& R,
                     const Eigen::Vector3f& t, int x, int y, Eigen::Vector3f* o,
                     Eigen::Vector3f* d) {
  if (rays != nullptr) {
    const Eigen::Vector3f& dc = rays->Dir(x, y);
    if (dc.x() != dc.x()) return false;
    *d = R * dc;
    *o = R * rays->origin + t;
    return true;
  }
  camera::Ray ray;
  if (!target.camera->Unproject({x, y}, &ray)) return false;
  *d = (target.T_world_camera.rotate(ray.direction)).cast<float>();
  *o = (target.T_world_camera * ray.origin).cast<float>();
  return true;
}

// WorldRay of pixels [x0, x1) of row y into o[0..), d[0..) (no ray: a zero origin and a NaN
// direction); from the table, the origin moved once for the row.
inline void WorldRayRow(const View& target, const RayTable* rays, const Eigen::Matrix3f& R,
                        const Eigen::Vector3f& t, int x0, int x1, int y, Eigen::Vector3f* o,
                        Eigen::Vector3f* d) {
  if (rays == nullptr) {
    for (int x = x0; x < x1; ++x) {
      if (!WorldRay(target, rays, R, t, x, y, &o[x - x0], &d[x - x0])) {
        o[x - x0] = Eigen::Vector3f::Zero();
        d[x - x0] = Eigen::Vector3f::Constant(kNaN);
      }
    }
    return;
  }
  const Eigen::Vector3f origin = R * rays->origin + t;
  const Eigen::Vector3f* dc = &rays->Dir(x0, y);
  for (int i = 0; i < x1 - x0; ++i) {
    if (dc[i].x() != dc[i].x()) {
      o[i] = Eigen::Vector3f::Zero();
      d[i] = Eigen::Vector3f::Constant(kNaN);
      continue;
    }
    d[i] = R * dc[i];
    o[i] = origin;
  }
}

constexpr int kProbes = 5;

// Whether a cell flagged as a silhouette may be interpolated after all: its centre and edge
// midpoints, traced, project into every source within max_interpolation_error_px of the
// interpolation of its corners.
bool InterpolationHolds(const ProxyGeometry* proxy, const View& target, const WarpOptions& options,
                        const Grid& g, std::span<const SourceGrid> sources, const RayTable* rays,
                        const Eigen::Matrix3f& R, const Eigen::Vector3f& t, int i, int j) {
  const int i1 = std::min(i + 1, g.grid_w - 1), j1 = std::min(j + 1, g.grid_h - 1);
  const std::size_t k00 = static_cast<std::size_t>(j) * g.grid_w + i;
  const std::size_t k10 = static_cast<std::size_t>(j) * g.grid_w + i1;
  const std::size_t k01 = static_cast<std::size_t>(j1) * g.grid_w + i;
  const std::size_t k11 = static_cast<std::size_t>(j1) * g.grid_w + i1;
  for (std::size_t k : {k00, k10, k01, k11}) {
    if (!IsPoint(g.points[k])) return false;
    for (const SourceGrid& s : sources) {
      if (s.sx[k] != s.sx[k]) return false;
    }
  }
  const int x0 = g.gx(i), y0 = g.gy(j), w = g.gx(i1) - x0, h = g.gy(j1) - y0;
  if (w < 2 || h < 2) return false;
  const int px[kProbes] = {x0 + w / 2, x0 + w / 2, x0, x0 + w, x0 + w / 2};
  const int py[kProbes] = {y0 + h / 2, y0, y0 + h / 2, y0 + h / 2, y0 + h};
  Eigen::Vector3f org[kProbes], dir[kProbes], pts[kProbes];
  for (int q = 0; q < kProbes; ++q) {
    if (!WorldRay(target, rays, R, t, px[q], py[q], &org[q], &dir[q])) return false;
  }
  proxy->IntersectStream(org, dir, options.proxy_offset, pts, nullptr, nullptr);
  const float tol2 =
      static_cast<float>(options.max_interpolation_error_px * options.max_interpolation_error_px);
  for (int q = 0; q < kProbes; ++q) {
    if (!IsPoint(pts[q])) return false;
    const float u = static_cast<float>(px[q] - x0) / static_cast<float>(w);
    const float v = static_cast<float>(py[q] - y0) / static_cast<float>(h);
    for (const SourceGrid& s : sources) {
      float sx = 0, sy = 0;
      ProjectInto(s, false, pts[q], &sx, &sy);
      if (sx != sx) return false;
      const auto lerp2 = [&](const std::vector<float>& a) {
        return (1 - u) * (1 - v) * a[k00] + u * (1 - v) * a[k10] + (1 - u) * v * a[k01] +
               u * v * a[k11];
      };
      const float ex = sx - lerp2(s.sx), ey = sy - lerp2(s.sy);
      if (ex * ex + ey * ey > tol2) return false;
    }
  }
  return true;
}

}  // namespace

void InitGrid(const camera::CameraModel& target, int step, bool at_infinity, Grid* g) {
  g->width = target.width();
  g->height = target.height();
  g->step = step;
  g->at_infinity = at_infinity;
  g->grid_w = g->width <= 1 ? 1 : (g->width - 1 + step - 1) / step + 1;
  g->grid_h = g->height <= 1 ? 1 : (g->height - 1 + step - 1) / step + 1;
  const std::size_t n = static_cast<std::size_t>(g->grid_w) * g->grid_h;
  g->points.assign(n, Eigen::Vector3f::Constant(kNaN));
  g->normals.assign(n, Eigen::Vector3f::Zero());
  g->depths.assign(n, 0.0f);
  g->refined.assign(static_cast<std::size_t>(g->cells_x()) * g->cells_y(), 0);
}

void SourceProjector::Set(const camera::CameraModel* c) {
  using M = camera::ParaboloidModel;
  camera = c;
  const std::span<const double> k = c->Parameters();
  paraboloid = std::string_view(c->ModelName()) == M::kName && k.size() == M::kNumParams;
  if (!paraboloid) return;
  focal_radius = k[M::kFocalRadius];
  cx = k[M::kCx];
  cy = k[M::kCy];
  const double tmax = std::tan(k[M::kMaxFieldAngleDeg] * (M_PI / 360.0));
  tmax2 = tmax * tmax;
}

void InitSource(const Grid& g, const View& source, SourceGrid* s) {
  s->camera = source.camera;
  s->projector.Set(source.camera);
  s->T_camera_world = source.T_world_camera.inverse();
  s->R_camera_world = s->T_camera_world.rotationMatrix().cast<float>();
  s->t_camera_world = s->T_camera_world.translation().cast<float>();
  s->sx.assign(g.points.size(), kNaN);
  s->sy.assign(g.points.size(), kNaN);
}

void CastGridRows(const ProxyGeometry* proxy, const View& target, const WarpOptions& options,
                  int j0, int j1, Grid* g, std::span<SourceGrid> sources, const RayTable* rays) {
  const Eigen::Matrix3f R = target.T_world_camera.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = target.T_world_camera.translation().cast<float>();
  const Eigen::Vector3f none = Eigen::Vector3f::Constant(kNaN);
  thread_local std::vector<Eigen::Vector3f> org, dir;
  org.resize(g->grid_w);
  dir.resize(g->grid_w);
  for (int j = j0; j < j1; ++j) {
    const std::size_t k0 = static_cast<std::size_t>(j) * g->grid_w;
    for (int i = 0; i < g->grid_w; ++i) {
      if (!WorldRay(target, rays, R, t, g->gx(i), g->gy(j), &org[i], &dir[i])) {
        org[i] = Eigen::Vector3f::Zero();
        dir[i] = none;
      }
    }
    if (g->at_infinity) {
      for (int i = 0; i < g->grid_w; ++i) {
        g->points[k0 + i] = dir[i];
        g->normals[k0 + i] = -dir[i];
        g->depths[k0 + i] = 1.0f;
      }
    } else {
      proxy->IntersectStream(std::span<const Eigen::Vector3f>(org.data(), g->grid_w),
                             std::span<const Eigen::Vector3f>(dir.data(), g->grid_w),
                             options.proxy_offset, g->points.data() + k0, g->normals.data() + k0,
                             g->depths.data() + k0);
    }
    for (SourceGrid& s : sources) {
      ProjectPoints(s, g->at_infinity, g->points.data() + k0, static_cast<std::size_t>(g->grid_w),
                    s.sx.data() + k0, s.sy.data() + k0);
    }
  }
}

void ClassifyCellRows(const WarpOptions& options, int j0, int j1, Grid* g) {
  const float cos_max = static_cast<float>(std::cos(options.max_normal_angle_deg * M_PI / 180.0));
  const float ratio = static_cast<float>(options.max_offset_ratio);
  const int cx = g->cells_x();
  for (int j = j0; j < j1; ++j) {
    for (int i = 0; i < cx; ++i) {
      const int i1 = std::min(i + 1, g->grid_w - 1), jj1 = std::min(j + 1, g->grid_h - 1);
      const std::size_t k[4] = {static_cast<std::size_t>(j) * g->grid_w + i,
                                static_cast<std::size_t>(j) * g->grid_w + i1,
                                static_cast<std::size_t>(jj1) * g->grid_w + i,
                                static_cast<std::size_t>(jj1) * g->grid_w + i1};
      int hits = 0;
      int first = -1;
      for (int c = 0; c < 4; ++c) {
        if (!IsPoint(g->points[k[c]])) continue;
        ++hits;
        if (first < 0) first = c;
      }
      std::uint8_t refine = 0;
      bool coplanar = true;
      if (hits > 0 && !g->at_infinity) {
        const Eigen::Vector3f& p0 = g->points[k[first]];
        const Eigen::Vector3f& n0 = g->normals[k[first]];
        for (int c = first + 1; c < 4; ++c) {
          if (!IsPoint(g->points[k[c]])) continue;
          const float offset = std::abs(n0.dot(g->points[k[c]] - p0));
          if (g->normals[k[c]].dot(n0) < cos_max ||
              offset > ratio * std::min(g->depths[k[first]], g->depths[k[c]])) {
            coplanar = false;
          }
        }
      }
      if (!coplanar) {
        refine = kTraceCell;
      } else if (hits > 0 && hits < 4) {
        // Corners without a ray (the mirror's rim, the image's edge) on one surface: each
        // pixel's ray meets that surface's plane, no tracing needed.
        refine = g->at_infinity ? kTraceCell : kPlaneCell;
      }
      g->refined[static_cast<std::size_t>(j) * cx + i] = refine;
    }
  }
}

std::size_t FillBand(const ProxyGeometry* proxy, const View& target, const WarpOptions& options,
                     const Grid& g, std::span<const SourceGrid> sources, int j0, int j1, int row0,
                     std::span<float* const> map_x, std::span<float* const> map_y,
                     const RayTable* rays, const LinearBlocks* linear) {
  const Eigen::Matrix3f R = target.T_world_camera.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = target.T_world_camera.translation().cast<float>();
  thread_local std::vector<Eigen::Vector3f> org, dir, pts;
  const int cx = g.cells_x();
  const std::size_t ns = sources.size();
  const std::size_t w = static_cast<std::size_t>(g.width);
  std::size_t traced = 0;
  for (int j = j0; j < j1; ++j) {
    const int y0 = g.gy(j), y_end = g.RowEnd(j);
    const int jj1 = std::min(j + 1, g.grid_h - 1);
    const float inv_h = 1.0f / static_cast<float>(std::max(g.gy(jj1) - y0, 1));
    for (int i = 0; i < cx; ++i) {
      const int x0 = g.gx(i), x_end = g.ColEnd(i);
      const int i1 = std::min(i + 1, g.grid_w - 1);
      const float inv_w = 1.0f / static_cast<float>(std::max(g.gx(i1) - x0, 1));
      const std::size_t k00 = static_cast<std::size_t>(j) * g.grid_w + i;
      const std::size_t k10 = static_cast<std::size_t>(j) * g.grid_w + i1;
      const std::size_t k01 = static_cast<std::size_t>(jj1) * g.grid_w + i;
      const std::size_t k11 = static_cast<std::size_t>(jj1) * g.grid_w + i1;
      const bool none = !IsPoint(g.points[k00]) && !IsPoint(g.points[k10]) &&
                        !IsPoint(g.points[k01]) && !IsPoint(g.points[k11]);
      if (none) {
        for (std::size_t s = 0; s < ns; ++s) {
          for (int y = y0; y < y_end; ++y) {
            std::fill_n(map_x[s] + static_cast<std::size_t>(y - row0) * w + x0, x_end - x0, kNaN);
            std::fill_n(map_y[s] + static_cast<std::size_t>(y - row0) * w + x0, x_end - x0, kNaN);
          }
        }
        continue;
      }
      std::uint8_t kind = g.refined[static_cast<std::size_t>(j) * cx + i];
      if (kind == kTraceCell && !g.at_infinity && options.max_interpolation_error_px > 0 &&
          InterpolationHolds(proxy, target, options, g, sources, rays, R, t, i, j)) {
        kind = 0;
        traced += kProbes;
      }
      if (kind != 0) {
        // A silhouette: every pixel's own ray, so edges stay sharp (traced, or met with the one
        // plane the cell's corners lie on).
        std::size_t kp = k00;
        for (std::size_t kk : {k00, k10, k01, k11}) {
          if (IsPoint(g.points[kk])) {
            kp = kk;
            break;
          }
        }
        const Eigen::Vector3f plane_p = g.points[kp];
        const Eigen::Vector3f plane_n = g.normals[kp];
        const int cw = x_end - x0;
        const std::size_t n = static_cast<std::size_t>(cw) * static_cast<std::size_t>(y_end - y0);
        org.resize(n);
        dir.resize(n);
        pts.resize(n);
        for (int y = y0; y < y_end; ++y) {
          const std::size_t q = static_cast<std::size_t>(y - y0) * cw;
          WorldRayRow(target, rays, R, t, x0, x_end, y, org.data() + q, dir.data() + q);
        }
        if (kind == kPlaneCell) {
          for (std::size_t q = 0; q < n; ++q) {
            pts[q] = Eigen::Vector3f::Constant(kNaN);
            if (dir[q].x() != dir[q].x()) continue;
            const float den = plane_n.dot(dir[q]);
            const float tt = std::abs(den) > 1e-12f ? plane_n.dot(plane_p - org[q]) / den : -1.0f;
            if (tt > 0) pts[q] = org[q] + tt * dir[q];
          }
        } else if (g.at_infinity) {
          for (std::size_t q = 0; q < n; ++q) pts[q] = dir[q];
          traced += n;
        } else {
          // One ray stream per cell: Embree traces it as packets.
          proxy->IntersectStream(org, dir, options.proxy_offset, pts.data(), nullptr, nullptr);
          traced += n;
        }
        // Each cell row is contiguous in the band's maps: projected straight into them.
        for (std::size_t s = 0; s < ns; ++s) {
          for (int y = y0; y < y_end; ++y) {
            const std::size_t q = static_cast<std::size_t>(y - y0) * cw;
            const std::size_t o = static_cast<std::size_t>(y - row0) * w + x0;
            ProjectPoints(sources[s], g.at_infinity, pts.data() + q, static_cast<std::size_t>(cw),
                          map_x[s] + o, map_y[s] + o);
          }
        }
        continue;
      }
      const auto seen_whole = [&](const SourceGrid& sg) {
        return sg.sx[k00] == sg.sx[k00] && sg.sx[k10] == sg.sx[k10] && sg.sx[k01] == sg.sx[k01] &&
               sg.sx[k11] == sg.sx[k11];
      };
      if (linear != nullptr && g.step == LinearBlocks::kBlock &&
          x_end - x0 == LinearBlocks::kBlock && ns <= 3 &&
          std::all_of(sources.begin(), sources.end(), seen_whole)) {
        const int b = x0 / LinearBlocks::kBlock;
        for (int y = y0; y < y_end; ++y) {
          const float v = static_cast<float>(y - y0) * inv_h;
          const std::size_t rb = static_cast<std::size_t>(y - row0) * linear->blocks + b;
          linear->linear[rb] = 1;
          float* prm = linear->params + rb * 12;
          for (std::size_t s = 0; s < ns; ++s) {
            // The same start and slope the per-pixel loop below uses.
            const SourceGrid& sg = sources[s];
            const float lx = sg.sx[k00] + v * (sg.sx[k01] - sg.sx[k00]);
            const float rx = sg.sx[k10] + v * (sg.sx[k11] - sg.sx[k10]);
            const float ly = sg.sy[k00] + v * (sg.sy[k01] - sg.sy[k00]);
            const float ry = sg.sy[k10] + v * (sg.sy[k11] - sg.sy[k10]);
            prm[4 * s] = lx;
            prm[4 * s + 1] = (rx - lx) * inv_w;
            prm[4 * s + 2] = ly;
            prm[4 * s + 3] = (ry - ly) * inv_w;
          }
        }
        continue;
      }
      for (std::size_t s = 0; s < ns; ++s) {
        const SourceGrid& sg = sources[s];
        const bool all = seen_whole(sg);
        for (int y = y0; y < y_end; ++y) {
          const float v = static_cast<float>(y - y0) * inv_h;
          float* ox = map_x[s] + static_cast<std::size_t>(y - row0) * w;
          float* oy = map_y[s] + static_cast<std::size_t>(y - row0) * w;
          if (all) {
            // Interpolated along the row: start and slope of the cell's left and right edges.
            const float lx = sg.sx[k00] + v * (sg.sx[k01] - sg.sx[k00]);
            const float rx = sg.sx[k10] + v * (sg.sx[k11] - sg.sx[k10]);
            const float ly = sg.sy[k00] + v * (sg.sy[k01] - sg.sy[k00]);
            const float ry = sg.sy[k10] + v * (sg.sy[k11] - sg.sy[k10]);
            const float dx = (rx - lx) * inv_w, dy = (ry - ly) * inv_w;
            for (int x = x0; x < x_end; ++x) {
              const float u = static_cast<float>(x - x0);
              ox[x] = lx + u * dx;
              oy[x] = ly + u * dy;
            }
          } else {
            // A corner this source does not see: project each pixel's interpolated point.
            for (int x = x0; x < x_end; ++x) {
              const float u = static_cast<float>(x - x0) * inv_w;
              const Eigen::Vector3f q = (1 - u) * (1 - v) * g.points[k00] +
                                        u * (1 - v) * g.points[k10] + (1 - u) * v * g.points[k01] +
                                        u * v * g.points[k11];
              ProjectInto(sg, g.at_infinity, q, &ox[x], &oy[x]);
            }
          }
        }
      }
    }
  }
  return traced;
}

bool RayTable::Matches(const camera::CameraModel& camera) const {
  if (dirs.empty() || camera.width() != width || camera.height() != height ||
      model != camera.ModelName()) {
    return false;
  }
  const std::span<const double> p = camera.Parameters();
  return std::equal(p.begin(), p.end(), params.begin(), params.end());
}

bool RayTable::Build(const camera::CameraModel& camera) {
  dirs.clear();
  if (!camera.IsCentral()) return false;
  model = camera.ModelName();
  const std::span<const double> p = camera.Parameters();
  params.assign(p.begin(), p.end());
  width = camera.width();
  height = camera.height();
  dirs.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height),
              Eigen::Vector3f::Constant(kNaN));
  bool have_origin = false;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      camera::Ray ray;
      if (!camera.Unproject({x, y}, &ray)) continue;
      if (!have_origin) {
        origin = ray.origin.cast<float>();
        have_origin = true;
      }
      dirs[static_cast<std::size_t>(y) * width + x] = ray.direction.cast<float>();
    }
  }
  return true;
}

void Texture::Build(const image::Image& rgb8) {
  width = rgb8.width();
  height = rgb8.height();
  stride = static_cast<std::size_t>(width) + 2;
  texels.assign(stride * (static_cast<std::size_t>(height) + 2) + kSlack, 0);
  for (int y = -1; y <= height; ++y) {
    const std::uint8_t* r = rgb8.row(std::clamp(y, 0, height - 1));
    std::uint32_t* o = texels.data() + static_cast<std::size_t>(y + 1) * stride;
    for (int x = -1; x <= width; ++x) {
      const std::uint8_t* p = r + std::ptrdiff_t{3} * std::clamp(x, 0, width - 1);
      o[x + 1] = static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
                 static_cast<std::uint32_t>(p[2]) << 16 | 0xff000000u;
    }
  }
}

}  // namespace detail

namespace {

std::vector<WarpField> Fields(const ProxyGeometry* proxy, const View& target,
                              const std::vector<View>& sources, const WarpOptions& options,
                              bool at_infinity) {
  if (target.camera == nullptr) throw std::invalid_argument("warp: target camera is null");
  for (const View& v : sources) {
    if (v.camera == nullptr) throw std::invalid_argument("warp: source camera is null");
  }
  if (Status s = options.Validate(); !s.ok()) throw std::invalid_argument(s.ToString());
  detail::Grid g;
  detail::InitGrid(*target.camera, at_infinity ? 8 : options.grid_step, at_infinity, &g);
  std::vector<detail::SourceGrid> sg(sources.size());
  for (std::size_t s = 0; s < sources.size(); ++s) detail::InitSource(g, sources[s], &sg[s]);
  detail::CastGridRows(proxy, target, options, 0, g.grid_h, &g, sg);
  detail::ClassifyCellRows(options, 0, g.cells_y(), &g);
  std::vector<WarpField> out(sources.size());
  std::vector<float*> mx, my;
  for (WarpField& f : out) {
    f.width = g.width;
    f.height = g.height;
    f.map_x.assign(static_cast<std::size_t>(g.width) * g.height, detail::kNaN);
    f.map_y.assign(f.map_x.size(), detail::kNaN);
    mx.push_back(f.map_x.data());
    my.push_back(f.map_y.data());
  }
  const std::size_t traced =
      detail::FillBand(proxy, target, options, g, sg, 0, g.cells_y(), 0, mx, my);
  for (WarpField& f : out) f.refined_pixels = at_infinity ? 0 : traced;
  return out;
}

}  // namespace

std::vector<WarpField> ComputeWarpFields(const ProxyGeometry& proxy, const View& target,
                                         const std::vector<View>& sources,
                                         const WarpOptions& options) {
  return Fields(&proxy, target, sources, options, false);
}

WarpField ComputeWarpField(const ProxyGeometry& proxy, const View& target, const View& source,
                           const WarpOptions& options) {
  return std::move(Fields(&proxy, target, {source}, options, false).front());
}

WarpField ComputeRotationField(const View& target, const View& source) {
  // Translations are ignored: the scene at infinity.
  View t = target, s = source;
  t.T_world_camera = geom::SE3d(target.T_world_camera.rotation(), geom::Vec3d::Zero());
  s.T_world_camera = geom::SE3d(source.T_world_camera.rotation(), geom::Vec3d::Zero());
  return std::move(Fields(nullptr, t, {s}, WarpOptions{}, true).front());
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
        std::uint8_t* px = o + std::ptrdiff_t{3} * x;
        px[0] = px[1] = px[2] = 0;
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
