// The feature warp (feature_warp.hpp). The triangulation in the view is common's Delaunay
// (CGAL); the rasterisation is a plain edge-function scan of each triangle's bounding box.
#include "soi/host/render/feature_warp.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "soi/common/navspace/delaunay2.hpp"

namespace soi::render {
namespace {

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

// Where the source camera sees a world point (NaN when it does not).
Eigen::Vector2f ProjectInto(const View& v, const geom::SE3d& T_cw, const Eigen::Vector3f& p) {
  Eigen::Vector2d px;
  const Eigen::Vector3d pc = T_cw * p.cast<double>();
  if (!v.camera->Project(pc, &px) || !v.camera->InImage(px)) return {kNaNf, kNaNf};
  return px.cast<float>();
}

}  // namespace

Status FeatureWarpOptions::Validate() const {
  if (fill_step_px < 4) return InvalidArgument("feature warp: fill_step_px must be >= 4");
  if (!(proxy_agreement_px > 0)) {
    return InvalidArgument("feature warp: proxy_agreement_px must be > 0");
  }
  if (!(max_affine_error_px > 0)) {
    return InvalidArgument("feature warp: max_affine_error_px must be > 0");
  }
  return Status::Ok();
}

FeatureMesh FeatureMesh::From(const features::FeatureSet& set) {
  FeatureMesh m;
  for (const features::GlobalFeature& f : set.features) {
    if (!f.triangulated()) continue;
    ++m.features_;
    const Eigen::Vector3f p = f.point.cast<float>();
    for (const features::Observation& o : f.observations) {
      m.by_image_[o.image].push_back({p, o.x, o.y});
    }
  }
  return m;
}

std::span<const FeatureMesh::Vertex> FeatureMesh::Of(nav::SampleId image) const {
  auto it = by_image_.find(image);
  if (it == by_image_.end()) return {};
  return it->second;
}

void ComputeFeatureField(std::span<const FeatureMesh::Vertex> vertices, const View& target,
                         const View& source, const ProxyGeometry* proxy,
                         std::span<const Eigen::Vector3f> target_dirs, const FeatureWarpOptions& o,
                         FeatureScratch* sc, float* map_x, float* map_y, FeatureFieldStats* stats,
                         std::uint8_t* use_feature) {
  const camera::CameraModel& tcam = *target.camera;
  const int W = tcam.width(), H = tcam.height();
  const std::size_t npix = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  std::fill_n(map_x, npix, kNaNf);
  std::fill_n(map_y, npix, kNaNf);
  if (use_feature != nullptr) std::fill_n(use_feature, npix, std::uint8_t{0});
  FeatureFieldStats local;
  FeatureFieldStats& st = stats != nullptr ? *stats : local;
  st = FeatureFieldStats{};
  const geom::SE3d T_tw = target.T_world_camera.inverse();
  const geom::SE3d T_sw = source.T_world_camera.inverse();
  const Eigen::Vector3d c_t = target.T_world_camera.translation();
  const Eigen::Matrix3d R_wt = target.T_world_camera.rotationMatrix();
  sc->q.clear();
  sc->point.clear();
  sc->src.clear();
  sc->depth.clear();
  sc->contradicted.clear();
  const int step = o.fill_step_px;
  const int bx = (W + step - 1) / step, by = (H + step - 1) / step;
  sc->bins.resize(static_cast<std::size_t>(bx) * static_cast<std::size_t>(by));
  for (auto& b : sc->bins) b.clear();
  // Where the view has a ray, as bytes (the rasteriser reads it per pixel; the rays are 12 bytes).
  bool stale = sc->valid_for != target_dirs.data() || sc->valid.size() != npix;
  // The same table address may hold another camera's rays: a sample of pixels must agree.
  for (std::size_t k = 0; k < 64 && !stale; ++k) {
    const std::size_t i = k * (npix / 64);
    stale = (sc->valid[i] != 0) != target_dirs[i].allFinite();
  }
  if (stale) {
    sc->valid.resize(npix);
    for (std::size_t i = 0; i < npix; ++i) sc->valid[i] = target_dirs[i].allFinite() ? 1 : 0;
    sc->valid_for = target_dirs.data();
  }
  const auto dir_at = [&](int x, int y) -> const Eigen::Vector3f& {
    return target_dirs[static_cast<std::size_t>(y) * static_cast<std::size_t>(W) +
                       static_cast<std::size_t>(x)];
  };

  // The source's features, where the view sees them. The source pixel is the observation
  // itself (what the globalization measured), the view's from the triangulated point.
  for (const FeatureMesh::Vertex& v : vertices) {
    const Eigen::Vector3d pc = T_tw * v.point.cast<double>();
    Eigen::Vector2d q;
    if (!tcam.Project(pc, &q) || !tcam.InImage(q)) continue;
    const int cx = std::clamp(static_cast<int>(q.x() / step), 0, bx - 1);
    const int cy = std::clamp(static_cast<int>(q.y() / step), 0, by - 1);
    sc->bins[static_cast<std::size_t>(cy) * static_cast<std::size_t>(bx) +
             static_cast<std::size_t>(cx)]
        .push_back(static_cast<int>(sc->q.size()));
    sc->q.push_back(q.cast<float>());
    sc->point.push_back(v.point);
    sc->src.push_back({v.x, v.y});
    sc->depth.push_back(static_cast<float>(pc.norm()));
    // Does the proxy agree? Its point on the view's ray through q, seen from the source.
    bool contradicted = proxy == nullptr;
    if (proxy != nullptr) {
      camera::Ray ray;
      ProxyHit hit;
      contradicted = true;
      if (tcam.Unproject(q, &ray) && proxy->Intersect(c_t, R_wt * ray.direction, &hit)) {
        const Eigen::Vector2f s = ProjectInto(source, T_sw, hit.point.cast<float>());
        contradicted = !s.allFinite() || (s - Eigen::Vector2f(v.x, v.y)).norm() >
                                             static_cast<float>(o.proxy_agreement_px);
      }
    }
    sc->contradicted.push_back(contradicted ? 1 : 0);
    st.contradicted += contradicted ? 1 : 0;
  }
  st.feature_vertices = static_cast<int>(sc->q.size());
  const std::size_t n_features = sc->q.size();

  // Fill vertices on a grid where no feature is within half a step. A node where the view has
  // no ray (outside an omnidirectional view's circle) moves toward the image centre to the
  // first pixel that has one, so the mesh reaches the rim.
  // The fill's depth search looks this many bins around a node, then takes the view's median.
  constexpr int kMaxRing = 6;
  double view_median_depth = 1e3;
  if (n_features > 0) {
    std::vector<float>& d = sc->sorted;
    d.assign(sc->depth.begin(), sc->depth.end());
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    view_median_depth = d[d.size() / 2];
  }
  std::vector<float>& near_depths = sc->sorted;
  for (int j = 0; j <= by; ++j) {
    for (int i = 0; i <= bx; ++i) {
      int x = std::min(i * step, W - 1), y = std::min(j * step, H - 1);
      if (!dir_at(x, y).allFinite()) {
        const float x0 = static_cast<float>(x), y0 = static_cast<float>(y);
        const float xc = 0.5f * static_cast<float>(W - 1), yc = 0.5f * static_cast<float>(H - 1);
        bool found = false;
        for (float t = 0.0625f; t <= 1.0f && !found; t += 0.0625f) {
          const int xt = static_cast<int>(std::lround(x0 + t * (xc - x0)));
          const int yt = static_cast<int>(std::lround(y0 + t * (yc - y0)));
          if (dir_at(xt, yt).allFinite()) {
            x = xt;
            y = yt;
            found = true;
          }
        }
        if (!found) continue;
      }
      // A feature near: no fill here.
      const int cx = std::min(x / step, bx - 1), cy = std::min(y / step, by - 1);
      bool near = false;
      near_depths.clear();
      for (int r = 1; r <= kMaxRing && near_depths.size() < 3; ++r) {
        for (int yy = std::max(cy - r, 0); yy <= std::min(cy + r, by - 1); ++yy) {
          for (int xx = std::max(cx - r, 0); xx <= std::min(cx + r, bx - 1); ++xx) {
            // The ring only (the inside was searched at smaller r), except at r = 1.
            if (r > 1 && std::abs(yy - cy) < r && std::abs(xx - cx) < r) continue;
            for (int k : sc->bins[static_cast<std::size_t>(yy) * static_cast<std::size_t>(bx) +
                                  static_cast<std::size_t>(xx)]) {
              const Eigen::Vector2f d =
                  sc->q[static_cast<std::size_t>(k)] -
                  Eigen::Vector2f(static_cast<float>(x), static_cast<float>(y));
              if (d.norm() < 0.5f * static_cast<float>(step)) near = true;
              near_depths.push_back(sc->depth[static_cast<std::size_t>(k)]);
            }
          }
        }
        if (near) break;
      }
      if (near) continue;
      const Eigen::Vector3d dir = R_wt * dir_at(x, y).cast<double>();
      Eigen::Vector3d p;
      ProxyHit hit;
      if (proxy != nullptr && proxy->Intersect(c_t, dir, &hit)) {
        p = hit.point;
      } else {
        // The nearest features' median depth; none within the ring: the view's median; no
        // feature in the whole view: as if at infinity.
        double depth = view_median_depth;
        if (!near_depths.empty()) {
          std::nth_element(
              near_depths.begin(),
              near_depths.begin() + static_cast<std::ptrdiff_t>(near_depths.size() / 2),
              near_depths.end());
          depth = near_depths[near_depths.size() / 2];
        }
        p = c_t + depth * dir;
      }
      const Eigen::Vector3f pf = p.cast<float>();
      sc->q.push_back({static_cast<float>(x), static_cast<float>(y)});
      sc->point.push_back(pf);
      sc->src.push_back(ProjectInto(source, T_sw, pf));
      sc->depth.push_back(static_cast<float>((p - c_t).norm()));
      sc->contradicted.push_back(0);
    }
  }
  st.fill_vertices = static_cast<int>(sc->q.size() - n_features);
  if (sc->q.size() < 3) return;

  std::vector<nav::Sample2>& samples = sc->samples;
  samples.resize(sc->q.size());
  for (std::size_t k = 0; k < sc->q.size(); ++k) {
    samples[k] = {static_cast<nav::SampleId>(k), sc->q[k].cast<double>()};
  }
  nav::Delaunay2 dt;
  dt.insert(samples);
  const std::vector<nav::Triangle> tris = dt.triangles();
  st.triangles = static_cast<int>(tris.size());
  // Each vertex's projected point, for the correction a split triangle carries (the observation
  // minus where the point projects: the triangulation residual, carried smoothly).
  std::vector<Eigen::Vector2f>& proj = sc->projected;
  proj.resize(sc->q.size());
  for (std::size_t k = 0; k < sc->q.size(); ++k) proj[k] = ProjectInto(source, T_sw, sc->point[k]);

  constexpr float kTol = -1e-5f;  // shared edges: a pixel on one is written by both, same value
  // One triangle of the view mapped affinely: its pixels get the barycentric combination of the
  // corners' source pixels. The weights are affine in x along a row (wa = wa0 + dwa x), so each
  // row is a span, found from the three edges.
  const auto raster = [&](const Eigen::Vector2f& qa, const Eigen::Vector2f& qb,
                          const Eigen::Vector2f& qc, const Eigen::Vector2f& sa,
                          const Eigen::Vector2f& sb, const Eigen::Vector2f& sc3,
                          std::uint8_t feature_here) {
    const float area = (qb - qa).x() * (qc - qa).y() - (qb - qa).y() * (qc - qa).x();
    if (!(std::abs(area) > 1e-6f)) return;
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({qa.x(), qb.x(), qc.x()}))));
    const int x1 =
        std::min(W - 1, static_cast<int>(std::floor(std::max({qa.x(), qb.x(), qc.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({qa.y(), qb.y(), qc.y()}))));
    const int y1 =
        std::min(H - 1, static_cast<int>(std::floor(std::max({qa.y(), qb.y(), qc.y()}))));
    const float inv = 1.0f / area;
    const float dwa = (qb.y() - qc.y()) * inv, dwb = (qc.y() - qa.y()) * inv;
    for (int y = y0; y <= y1; ++y) {
      const float py = static_cast<float>(y);
      const float wa0 = (qb.x() * (qc.y() - py) - (qb.y() - py) * qc.x()) * inv;
      const float wb0 = (qc.x() * (qa.y() - py) - (qc.y() - py) * qa.x()) * inv;
      // The row's span inside all three edges, widened a little (the per-pixel test decides).
      float lo = static_cast<float>(x0), hi = static_cast<float>(x1);
      bool empty = false;
      const auto clip = [&](float w0, float dw) {
        if (std::abs(dw) < 1e-12f) {
          empty = empty || w0 < kTol;
        } else if (dw > 0) {
          lo = std::max(lo, (kTol - w0) / dw - 0.01f);
        } else {
          hi = std::min(hi, (kTol - w0) / dw + 0.01f);
        }
      };
      clip(wa0, dwa);
      clip(wb0, dwb);
      clip(1.0f - wa0 - wb0, -dwa - dwb);
      if (empty || !(lo <= hi)) continue;
      const int xl = std::max(x0, static_cast<int>(std::ceil(lo)));
      const int xr = std::min(x1, static_cast<int>(std::floor(hi)));
      const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(W);
      for (int x = xl; x <= xr; ++x) {
        const float px = static_cast<float>(x);
        const float wa = wa0 + dwa * px, wb = wb0 + dwb * px;
        const float wc = 1.0f - wa - wb;
        if (wa < kTol || wb < kTol || wc < kTol) continue;
        const std::size_t i = row + static_cast<std::size_t>(x);
        if (sc->valid[i] == 0) continue;
        map_x[i] = wa * sa.x() + wb * sb.x() + wc * sc3.x();
        map_y[i] = wa * sa.y() + wb * sb.y() + wc * sc3.y();
        if (use_feature != nullptr) use_feature[i] = feature_here;
      }
    }
  };
  // Where the source's omnidirectional mapping bends inside a triangle (more than
  // max_affine_error_px at its centroid or an edge's midpoint), the triangle is split in four,
  // the new corners mapped through the source camera from their barycentric 3-D points, the
  // corners' residuals (observation minus projection) carried along, down to 1/32 of its size.
  struct Corner {
    Eigen::Vector2f q;     // view
    Eigen::Vector3f P;     // world
    Eigen::Vector2f s;     // source pixel
    Eigen::Vector2f corr;  // observation minus projection
  };
  const auto mid = [&](const Corner& u, const Corner& v) {
    Corner m{0.5f * (u.q + v.q), 0.5f * (u.P + v.P), {}, 0.5f * (u.corr + v.corr)};
    m.s = ProjectInto(source, T_sw, m.P) + m.corr;
    return m;
  };
  const auto bent = [&](const Corner& a, const Corner& b, const Corner& c) {
    const Eigen::Vector3f bary_probe[4] = {
        {1.f / 3, 1.f / 3, 1.f / 3}, {0.5f, 0.5f, 0}, {0, 0.5f, 0.5f}, {0.5f, 0, 0.5f}};
    for (const Eigen::Vector3f& w : bary_probe) {
      const Eigen::Vector3f P = w[0] * a.P + w[1] * b.P + w[2] * c.P;
      const Eigen::Vector2f exact =
          ProjectInto(source, T_sw, P) + w[0] * a.corr + w[1] * b.corr + w[2] * c.corr;
      const Eigen::Vector2f lin = w[0] * a.s + w[1] * b.s + w[2] * c.s;
      if (!exact.allFinite() || (exact - lin).norm() > o.max_affine_error_px) return true;
    }
    return false;
  };
  constexpr int kSplitDepth = 5;  // a split triangle's pieces: down to 1/32 of its size
  std::function<void(const Corner&, const Corner&, const Corner&, int, std::uint8_t)> fill =
      [&](const Corner& a, const Corner& b, const Corner& c, int depth, std::uint8_t here) {
        if (!a.s.allFinite() || !b.s.allFinite() || !c.s.allFinite()) return;
        if (depth == 0 || !bent(a, b, c)) {
          raster(a.q, b.q, c.q, a.s, b.s, c.s, here);
          return;
        }
        if (depth == kSplitDepth) ++st.per_pixel_triangles;
        const Corner ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
        fill(a, ab, ca, depth - 1, here);
        fill(ab, b, bc, depth - 1, here);
        fill(ca, bc, c, depth - 1, here);
        fill(ab, bc, ca, depth - 1, here);
      };
  for (const nav::Triangle& t : tris) {
    const auto a = static_cast<std::size_t>(t.ids[0]), b = static_cast<std::size_t>(t.ids[1]),
               c = static_cast<std::size_t>(t.ids[2]);
    if (!sc->src[a].allFinite() || !sc->src[b].allFinite() || !sc->src[c].allFinite()) continue;
    const std::uint8_t here =
        (sc->contradicted[a] | sc->contradicted[b] | sc->contradicted[c]) != 0 ? 1 : 0;
    const auto corner = [&](std::size_t k) {
      const Eigen::Vector2f corr =
          proj[k].allFinite() ? Eigen::Vector2f(sc->src[k] - proj[k]) : Eigen::Vector2f::Zero();
      return Corner{sc->q[k], sc->point[k], sc->src[k], corr};
    };
    const Corner ca = corner(a), cb = corner(b), cc = corner(c);
    fill(ca, cb, cc, kSplitDepth, here);
  }
}

}  // namespace soi::render
