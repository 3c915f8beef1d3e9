#include "soi/host/vdgm/close_up.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "soi/common/navspace/sphere.hpp"
#include "soi/common/raytrace/proxy_geometry.hpp"

namespace soi::vdgm {

namespace {

using geom::Vec3d;
using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Bilinear RGB at a pixel position (centres at integers); false outside the image.
bool SampleRgb(const image::Image& img, double u, double v, Vec3d* c) {
  const int w = img.width(), h = img.height();
  if (!(u >= 0 && v >= 0 && u <= w - 1 && v <= h - 1)) return false;
  const int x0 = std::min(static_cast<int>(u), w - 2 < 0 ? 0 : w - 2);
  const int y0 = std::min(static_cast<int>(v), h - 2 < 0 ? 0 : h - 2);
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const double fx = u - x0, fy = v - y0;
  auto at = [&](int x, int y) {
    const std::uint8_t* p = img.view().row(y) + 3 * x;
    return Vec3d(p[0], p[1], p[2]);
  };
  *c = (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x1, y0)) +
       fy * ((1 - fx) * at(x0, y1) + fx * at(x1, y1));
  return true;
}

// Barycentric coordinates of q, projected onto the plane of triangle (a, b, c).
Vec3d Barycentric(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& q) {
  const Vec3d n = (b - a).cross(c - a);
  const double area = n.squaredNorm();
  const double wa = (c - b).cross(q - b).dot(n) / area, wb = (a - c).cross(q - c).dot(n) / area;
  return {wa, wb, 1 - wa - wb};
}

struct View {
  std::unique_ptr<camera::CameraModel> camera;
  geom::SE3d T_world_camera, T_camera_world;
  Vec3d centre;
  image::Image rgb;
  std::vector<std::uint8_t> mask;
  DepthMap mesh_depth;         // e_n
  std::vector<int> triangles;  // incident triangles of the cameras' Delaunay
};

}  // namespace

struct CloseUpRenderer::Impl {
  explicit Impl(raytrace::ProxyGeometry g) : mesh(std::move(g)) {}
  raytrace::ProxyGeometry mesh;
  scene::TriangleMesh rough;  // less the dropped faces
  std::vector<Vec3d> vertex_colour;
  std::vector<View> views;
  std::vector<std::array<int, 3>> triangles;  // view indices
  int dropped_faces = 0;
  DepthModifier modifier;
  DepthMap rough_depth, depth;
  std::vector<std::uint32_t> hit_face;
};

namespace {

// The rough mesh's depth (distance along the pixel ray) at a camera, and the face each pixel
// sees. Rays are cast only inside the projection of the mesh's bounding box when every corner is
// in front of a pinhole camera (the box's image then bounds the mesh's; the margin covers a mild
// lens distortion), over the whole image otherwise.
DepthMap CastDepth(const raytrace::ProxyGeometry& mesh, const scene::TriangleMesh& verts,
                   const camera::CameraModel& cam, const geom::SE3d& T_world_camera,
                   std::vector<std::uint32_t>* faces) {
  DepthMap d;
  d.width = cam.width();
  d.height = cam.height();
  d.depth.assign(static_cast<std::size_t>(d.width) * static_cast<std::size_t>(d.height), 0.0f);
  if (faces) faces->assign(d.depth.size(), raytrace::ProxyHit::kNoTriangle);
  int x0 = 0, y0 = 0, x1 = d.width - 1, y1 = d.height - 1;
  if (std::string(cam.ModelName()) == "pinhole_radtan" && !verts.vertices.empty()) {
    const auto [lo, hi] = scene::Bounds(verts);
    const geom::SE3d T_camera_world = T_world_camera.inverse();
    double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
    bool all = true;
    for (int c = 0; c < 8 && all; ++c) {
      const Vec3d corner(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z());
      Eigen::Vector2d px;
      all = cam.Project(T_camera_world * corner, &px);
      if (!all) break;
      u0 = std::min(u0, px.x());
      v0 = std::min(v0, px.y());
      u1 = std::max(u1, px.x());
      v1 = std::max(v1, px.y());
    }
    if (all) {
      const double margin = 4 + 0.02 * std::max(d.width, d.height);
      x0 = std::max(0, static_cast<int>(std::floor(u0 - margin)));
      y0 = std::max(0, static_cast<int>(std::floor(v0 - margin)));
      x1 = std::min(d.width - 1, static_cast<int>(std::ceil(u1 + margin)));
      y1 = std::min(d.height - 1, static_cast<int>(std::ceil(v1 + margin)));
    }
  }
  camera::Ray ray;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if (!cam.Unproject({x, y}, &ray)) continue;
      const Vec3d o = T_world_camera * ray.origin;
      const Vec3d dir = T_world_camera.rotate(ray.direction).normalized();
      raytrace::ProxyHit hit;
      if (!mesh.Intersect(o, dir, &hit)) continue;
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(d.width) +
                            static_cast<std::size_t>(x);
      d.depth[i] = hit.distance;
      if (faces) (*faces)[i] = hit.triangle;
    }
  }
  return d;
}

Result<raytrace::ProxyGeometry> BuildMesh(const scene::TriangleMesh& in, scene::TriangleMesh* kept,
                                          int* dropped) {
  if (in.vertices.empty() || in.faces.empty()) return InvalidArgument("rough mesh: no faces");
  scene::Proxy p;
  p.vertices = in.vertices;
  *dropped = 0;
  const int nv = static_cast<int>(in.vertices.size());
  for (std::size_t k = 0; k < in.faces.size(); ++k) {
    const auto& f = in.faces[k];
    for (int i : f) {
      if (i < 0 || i >= nv) {
        return InvalidArgument(
            fmt::format("rough mesh: face {} vertex index {} (expected 0..{})", k, i, nv - 1));
      }
    }
    const Vec3d n =
        (in.vertices[static_cast<std::size_t>(f[1])] - in.vertices[static_cast<std::size_t>(f[0])])
            .cross(in.vertices[static_cast<std::size_t>(f[2])] -
                   in.vertices[static_cast<std::size_t>(f[0])]);
    if (!(n.norm() > 1e-14)) {  // a reconstruction's slivers: dropped, counted
      ++*dropped;
      continue;
    }
    p.triangles.push_back(f);
  }
  if (p.triangles.empty()) return InvalidArgument("rough mesh: every face is degenerate");
  kept->vertices = p.vertices;
  kept->faces = p.triangles;
  return raytrace::ProxyGeometry::Build(p);
}

}  // namespace

const char* CloseUpMethodName(CloseUpMethod m) {
  switch (m) {
    case CloseUpMethod::kModelBased: return "model";
    case CloseUpMethod::kVdtm: return "vdtm";
    case CloseUpMethod::kVdgmVdtm: return "vdgm";
  }
  return "?";
}

Result<CloseUpMethod> ParseCloseUpMethod(const std::string& name) {
  for (CloseUpMethod m :
       {CloseUpMethod::kModelBased, CloseUpMethod::kVdtm, CloseUpMethod::kVdgmVdtm})
    if (name == CloseUpMethodName(m)) return m;
  return InvalidArgument("close-up method: " + name + ": expected model, vdtm or vdgm");
}

Status CloseUpOptions::Validate() const {
  if (!(visibility_m > 0)) return InvalidArgument("visibility_m (theta_VC): expected > 0");
  return vdgm.Validate();
}

CloseUpRenderer::CloseUpRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CloseUpRenderer::~CloseUpRenderer() = default;
int CloseUpRenderer::views() const {
  return static_cast<int>(impl_->views.size());
}
int CloseUpRenderer::dropped_faces() const {
  return impl_->dropped_faces;
}
int CloseUpRenderer::triangles() const {
  return static_cast<int>(impl_->triangles.size());
}

Result<std::unique_ptr<CloseUpRenderer>> CloseUpRenderer::Create(const scene::TriangleMesh& rough,
                                                                 std::vector<InputView> inputs) {
  if (inputs.empty()) return InvalidArgument("close-up: no input views");
  scene::TriangleMesh kept;
  int dropped = 0;
  SOI_ASSIGN_OR_RETURN(raytrace::ProxyGeometry g, BuildMesh(rough, &kept, &dropped));
  auto impl = std::make_unique<Impl>(std::move(g));
  impl->rough = std::move(kept);
  impl->dropped_faces = dropped;
  Vec3d centre = Vec3d::Zero();
  for (const Vec3d& v : impl->rough.vertices) centre += v;
  centre /= static_cast<double>(impl->rough.vertices.size());
  for (std::size_t n = 0; n < inputs.size(); ++n) {
    InputView& in = inputs[n];
    const std::string where = "view " + std::to_string(n);
    auto cam = camera::CreateCameraModel(in.camera);
    if (!cam.ok()) return cam.status().WithContext(where);
    View v;
    v.camera = std::move(*cam);
    if (in.rgb.width() != v.camera->width() || in.rgb.height() != v.camera->height() ||
        in.rgb.format() != image::PixelFormat::kRgb8) {
      return InvalidArgument(fmt::format(
          "{}: image {}x{} {}, expected {}x{} rgb8", where, in.rgb.width(), in.rgb.height(),
          image::PixelFormatName(in.rgb.format()), v.camera->width(), v.camera->height()));
    }
    if (!in.mask.empty() && in.mask.size() != static_cast<std::size_t>(in.rgb.width()) *
                                                  static_cast<std::size_t>(in.rgb.height())) {
      return InvalidArgument(fmt::format("{}: mask of {} values, expected {}", where,
                                         in.mask.size(), in.rgb.width() * in.rgb.height()));
    }
    v.T_world_camera = in.T_world_camera;
    v.T_camera_world = in.T_world_camera.inverse();
    v.centre = in.T_world_camera.translation();
    v.rgb = std::move(in.rgb);
    v.mask = std::move(in.mask);
    v.mesh_depth = CastDepth(impl->mesh, impl->rough, *v.camera, v.T_world_camera, nullptr);
    impl->views.push_back(std::move(v));
  }
  // The cameras' directions from the object on the sphere (navspace's Delaunay, CGAL).
  nav::SphereDelaunay sphere;
  for (std::size_t n = 0; n < impl->views.size(); ++n) {
    const Vec3d d = impl->views[n].centre - centre;
    if (d.norm() > 0) sphere.insert(static_cast<nav::SampleId>(n), d);
  }
  for (const nav::Triangle& t : sphere.triangles()) {
    const std::array<int, 3> tri{static_cast<int>(t.ids[0]), static_cast<int>(t.ids[1]),
                                 static_cast<int>(t.ids[2])};
    const int k = static_cast<int>(impl->triangles.size());
    impl->triangles.push_back(tri);
    for (int n : tri) impl->views[static_cast<std::size_t>(n)].triangles.push_back(k);
  }
  // Vertex colours for the model-based baseline: the mean over the views that see the vertex,
  // weighted by how squarely they see it (the reconstruction's own texture, Jancosek-Pajdla).
  const std::size_t nv = impl->rough.vertices.size();
  const std::vector<Vec3d> normal = scene::VertexNormals(impl->rough);
  impl->vertex_colour.assign(nv, Vec3d(128, 128, 128));
  for (std::size_t i = 0; i < nv; ++i) {
    const Vec3d& p = impl->rough.vertices[i];
    Vec3d sum = Vec3d::Zero();
    double wsum = 0;
    for (const View& v : impl->views) {
      const Vec3d to_cam = v.centre - p;
      const double cosine = normal[i].norm() > 0 ? normal[i].dot(to_cam.normalized()) : 1.0;
      if (cosine <= 0) continue;
      Eigen::Vector2d px;
      if (!v.camera->Project(v.T_camera_world * p, &px) || !v.camera->InImage(px)) continue;
      const int x = static_cast<int>(std::lround(px.x())),
                y = static_cast<int>(std::lround(px.y()));
      if (x < 0 || y < 0 || x >= v.mesh_depth.width || y >= v.mesh_depth.height) continue;
      const float e =
          v.mesh_depth
              .depth[static_cast<std::size_t>(y) * static_cast<std::size_t>(v.mesh_depth.width) +
                     static_cast<std::size_t>(x)];
      if (e > 0 && to_cam.norm() - e > 0.01) continue;  // hidden
      Vec3d c;
      if (!SampleRgb(v.rgb, px.x(), px.y(), &c)) continue;
      sum += cosine * c;
      wsum += cosine;
    }
    if (wsum > 0) impl->vertex_colour[i] = sum / wsum;
  }
  return std::unique_ptr<CloseUpRenderer>(new CloseUpRenderer(std::move(impl)));
}

Status CloseUpRenderer::Render(const camera::CameraModel& user, const geom::SE3d& T_world_user,
                               const CloseUpOptions& o, CloseUpFrame* out, CloseUpStats* stats) {
  SOI_RETURN_IF_ERROR(o.Validate());
  Impl& m = *impl_;
  *stats = {};
  const int w = user.width(), h = user.height();
  const std::size_t npx = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  out->rgb = image::Image(w, h, image::PixelFormat::kRgb8);
  out->alpha.assign(npx, 0.0f);
  for (int y = 0; y < h; ++y) std::fill_n(out->rgb.view().row(y), 3 * w, std::uint8_t{0});

  Clock::time_point t0 = Clock::now();
  m.rough_depth = CastDepth(m.mesh, m.rough, user, T_world_user, &m.hit_face);
  for (float d : m.rough_depth.depth) stats->mesh_pixels += d > 0;
  stats->depth_ms = MsSince(t0);
  const DepthMap* depth = &m.rough_depth;
  if (o.method == CloseUpMethod::kVdgmVdtm) {
    t0 = Clock::now();
    SOI_RETURN_IF_ERROR(m.modifier.Modify(m.rough_depth, o.vdgm, &m.depth, &stats->vdgm));
    depth = &m.depth;
    stats->vdgm_ms = MsSince(t0);
  }
  t0 = Clock::now();
  const Vec3d t_u = T_world_user.translation();
  const bool use_masks = o.method == CloseUpMethod::kVdgmVdtm;
  const std::size_t nviews = m.views.size();
  std::vector<int> order(nviews);
  std::vector<double> sim(nviews);
  camera::Ray ray;
  auto put = [&](int x, int y, const Vec3d& c, double a) {
    std::uint8_t* p = out->rgb.view().row(y) + 3 * x;
    for (int k = 0; k < 3; ++k)
      p[k] = static_cast<std::uint8_t>(std::clamp(std::lround(c[k]), 0L, 255L));
    out->alpha[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
               static_cast<std::size_t>(x)] = static_cast<float>(a);
  };
  // Where p falls in view n, whether it is visible there (Eq. 3), its colour and mask.
  struct Seen {
    bool visible = false;
    Vec3d colour = Vec3d::Zero();
    bool foreground = false;
  };
  auto look = [&](const View& v, const Vec3d& p) {
    Seen s;
    Eigen::Vector2d px;
    if (!v.camera->Project(v.T_camera_world * p, &px) || !v.camera->InImage(px)) return s;
    const int x = std::clamp(static_cast<int>(std::lround(px.x())), 0, v.mesh_depth.width - 1);
    const int y = std::clamp(static_cast<int>(std::lround(px.y())), 0, v.mesh_depth.height - 1);
    const std::size_t i =
        static_cast<std::size_t>(y) * static_cast<std::size_t>(v.mesh_depth.width) +
        static_cast<std::size_t>(x);
    const float e = v.mesh_depth.depth[i];
    const double d = (p - v.centre).norm();
    if (e > 0 && d - e >= o.visibility_m) return s;  // occluded by the mesh
    if (!SampleRgb(v.rgb, px.x(), px.y(), &s.colour)) return s;
    s.visible = true;
    s.foreground = !use_masks || v.mask.empty() || v.mask[i] != 0;
    return s;
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i =
          static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
      const float d = depth->depth[i];
      if (!(d > 0) || !user.Unproject({x, y}, &ray)) continue;
      const Vec3d p =
          T_world_user * (ray.origin + static_cast<double>(d) * ray.direction.normalized());
      if (o.method == CloseUpMethod::kModelBased) {
        const std::uint32_t f = m.hit_face[i];
        if (f == raytrace::ProxyHit::kNoTriangle) continue;
        const auto& tri = m.rough.faces[f];
        const Vec3d& a = m.rough.vertices[static_cast<std::size_t>(tri[0])];
        const Vec3d& b = m.rough.vertices[static_cast<std::size_t>(tri[1])];
        const Vec3d& c = m.rough.vertices[static_cast<std::size_t>(tri[2])];
        const Vec3d wt = Barycentric(a, b, c, p);
        put(x, y,
            wt[0] * m.vertex_colour[static_cast<std::size_t>(tri[0])] +
                wt[1] * m.vertex_colour[static_cast<std::size_t>(tri[1])] +
                wt[2] * m.vertex_colour[static_cast<std::size_t>(tri[2])],
            1.0);
        continue;
      }
      // Eq. 4-5: the most similar view that sees p.
      const Vec3d to_u = (t_u - p).normalized();
      for (std::size_t n = 0; n < nviews; ++n)
        sim[n] = to_u.dot((m.views[n].centre - p).normalized()) + 1;
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](int a, int b) {
        return sim[static_cast<std::size_t>(a)] > sim[static_cast<std::size_t>(b)];
      });
      int best = -1;
      Seen best_seen;
      for (int n : order) {
        best_seen = look(m.views[static_cast<std::size_t>(n)], p);
        if (best_seen.visible) {
          best = n;
          break;
        }
      }
      if (best < 0) {
        ++stats->unseen;
        continue;
      }
      // Eq. 6-7: the incident triangle the segment t_U -> p crosses.
      bool blended = false, found = false;
      for (int k : m.views[static_cast<std::size_t>(best)].triangles) {
        const auto& tri = m.triangles[static_cast<std::size_t>(k)];
        const Vec3d& a = m.views[static_cast<std::size_t>(tri[0])].centre;
        const Vec3d& b = m.views[static_cast<std::size_t>(tri[1])].centre;
        const Vec3d& c = m.views[static_cast<std::size_t>(tri[2])].centre;
        const Vec3d n = (b - a).cross(c - a);
        const double denom = n.dot(t_u - p);
        if (std::abs(denom) < 1e-12) continue;
        const double s = n.dot(a - p) / denom;
        const Vec3d wq = Barycentric(a, b, c, p + s * (t_u - p));
        const double wa = wq[0], wb = wq[1], wc = wq[2];
        if (wa < -1e-9 || wb < -1e-9 || wc < -1e-9) continue;
        found = true;
        const Seen sa = look(m.views[static_cast<std::size_t>(tri[0])], p);
        const Seen sb = look(m.views[static_cast<std::size_t>(tri[1])], p);
        const Seen sc = look(m.views[static_cast<std::size_t>(tri[2])], p);
        if (!sa.visible || !sb.visible || !sc.visible) break;  // Eq. 10
        // Eq. 8 over the foreground pixels of the three.
        const double fa = wa * sa.foreground, fb = wb * sb.foreground, fc = wc * sc.foreground;
        const double alpha = fa + fb + fc;
        if (alpha > 0) put(x, y, (fa * sa.colour + fb * sb.colour + fc * sc.colour) / alpha, alpha);
        blended = true;
        ++stats->blended;
        break;
      }
      if (!blended) {
        (found ? stats->occluded : stats->no_triangle)++;
        if (best_seen.foreground) put(x, y, best_seen.colour, 1.0);
      }
    }
  }
  for (float a : out->alpha) stats->object_pixels += a > 0;
  stats->colour_ms = MsSince(t0);
  return Status::Ok();
}

Status CloseUpRenderer::MaskWithGrabCut(int margin_px, int iterations,
                                        const std::function<void(int, int)>& on_view) {
  const int n = static_cast<int>(impl_->views.size());
  for (int k = 0; k < n; ++k) {
    View& v = impl_->views[static_cast<std::size_t>(k)];
    Result<std::vector<std::uint8_t>> m = GrabCutMask(v.rgb, v.mesh_depth, margin_px, iterations);
    if (!m.ok()) return m.status().WithContext("view " + std::to_string(k));
    v.mask = std::move(*m);
    if (on_view) on_view(k + 1, n);
  }
  return Status::Ok();
}

Status CloseUpRenderer::Composite(const CloseUpFrame& f, const image::Image& bg,
                                  image::Image* out) {
  const int w = f.rgb.width(), h = f.rgb.height();
  if (bg.width() != w || bg.height() != h || bg.format() != image::PixelFormat::kRgb8) {
    return InvalidArgument(fmt::format("composite: background {}x{} {}, expected {}x{} rgb8",
                                       bg.width(), bg.height(), image::PixelFormatName(bg.format()),
                                       w, h));
  }
  *out = image::Image(w, h, image::PixelFormat::kRgb8);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* a = f.rgb.view().row(y);
    const std::uint8_t* b = bg.view().row(y);
    std::uint8_t* o = out->view().row(y);
    for (int x = 0; x < w; ++x) {
      const float al = f.alpha[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                               static_cast<std::size_t>(x)];
      for (int k = 0; k < 3; ++k)
        o[3 * x + k] =
            static_cast<std::uint8_t>(std::lround(al * a[3 * x + k] + (1 - al) * b[3 * x + k]));
    }
  }
  return Status::Ok();
}

Result<std::vector<std::uint8_t>> GrabCutMask(const image::Image& rgb, const DepthMap& mesh_depth,
                                              int margin_px, int iterations) {
  const int w = rgb.width(), h = rgb.height();
  if (rgb.format() != image::PixelFormat::kRgb8)
    return InvalidArgument("GrabCut: expected an rgb8 image");
  if (mesh_depth.width != w || mesh_depth.height != h)
    return InvalidArgument(fmt::format("GrabCut: mesh depth of {}x{}, the image {}x{}",
                                       mesh_depth.width, mesh_depth.height, w, h));
  if (margin_px < 1 || iterations < 1)
    return InvalidArgument("GrabCut: margin_px and iterations must be >= 1");
  cv::Mat bin(h, w, CV_8UC1), inner, outer;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) bin.at<std::uint8_t>(y, x) = mesh_depth.Has(x, y) ? 255 : 0;
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * margin_px + 1, 2 * margin_px + 1});
  cv::erode(bin, inner, kernel);
  cv::dilate(bin, outer, kernel);
  cv::Mat mask(h, w, CV_8UC1, cv::Scalar(cv::GC_BGD));
  mask.setTo(cv::GC_PR_BGD, outer);
  mask.setTo(cv::GC_PR_FGD, bin);
  mask.setTo(cv::GC_FGD, inner);
  if (cv::countNonZero(bin) == 0) return std::vector<std::uint8_t>(mesh_depth.depth.size(), 0);
  cv::Mat bgr;
  cv::cvtColor(rgb.view().AsMat(), bgr, cv::COLOR_RGB2BGR);
  cv::Mat bgd, fgd;
  cv::grabCut(bgr, mask, cv::Rect(), bgd, fgd, iterations, cv::GC_INIT_WITH_MASK);
  std::vector<std::uint8_t> out(mesh_depth.depth.size());
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* r = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x)
      out[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
          (r[x] == cv::GC_FGD || r[x] == cv::GC_PR_FGD) ? 1 : 0;
  }
  return out;
}

}  // namespace soi::vdgm
