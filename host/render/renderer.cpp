#include "soi/host/render/renderer.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>

#include "blend_kernel.hpp"
#include "warp_kernel.hpp"

namespace soi::render {

const char* MethodName(Method method) {
  switch (method) {
    case Method::kNearest: return "nearest";
    case Method::kBlend: return "blend";
    case Method::kProxy: return "proxy";
    case Method::kFeature: return "feature";
  }
  return "?";
}

Result<Method> ParseMethod(const std::string& name) {
  for (Method m : {Method::kNearest, Method::kBlend, Method::kProxy, Method::kFeature}) {
    if (name == MethodName(m)) return m;
  }
  return InvalidArgument("method \"" + name +
                         "\" is unknown (expected nearest, blend, proxy or feature)");
}

Status RendererOptions::Validate() const {
  if (threads < 1 || threads > 256) {
    return InvalidArgument("renderer options: threads is " + std::to_string(threads) +
                           " (expected 1..256)");
  }
  if (Status s = feature_warp.Validate(); !s.ok()) return s;
  return warp.Validate();
}

// ---------------------------------------------------------------- BandPool

BandPool::BandPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { Work(i); });
}

BandPool::~BandPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  start_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void BandPool::Run(int n, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  std::unique_lock<std::mutex> lock(mu_);
  fn_ = &fn;
  n_ = n;
  next_ = 0;
  active_ = static_cast<int>(workers_.size());
  ++generation_;
  lock.unlock();
  start_.notify_all();
  for (;;) {
    lock.lock();
    const int i = next_ < n_ ? next_++ : -1;
    lock.unlock();
    if (i < 0) break;
    fn(i, 0);
  }
  lock.lock();
  done_.wait(lock, [this] { return active_ == 0; });
  fn_ = nullptr;
}

void BandPool::Work(int slot) {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    start_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    for (;;) {
      const int i = next_ < n_ ? next_++ : -1;
      if (i < 0) break;
      const auto* fn = fn_;
      lock.unlock();
      (*fn)(i, slot);
      lock.lock();
    }
    if (--active_ == 0) done_.notify_all();
  }
}

// ---------------------------------------------------------------- renderer

struct NovelViewRenderer::Scratch {
  detail::Grid grid;
  std::vector<detail::SourceGrid> sources;
  // Per pool slot: the band's source coordinates, per source.
  std::vector<std::vector<std::vector<float>>> map_x, map_y;
  // Per pool slot: the band's interpolated blocks (detail::LinearBlocks).
  std::vector<std::vector<std::uint8_t>> linear;
  std::vector<std::vector<float>> linear_params;
  std::vector<std::size_t> traced, covered;
  // The feature warp: full-frame source coordinates per image, scratch per pool slot.
  std::vector<float> feature_x[3], feature_y[3];
  std::vector<std::uint8_t> use_feature[3];
  // A non-central view camera's ray directions (the RayTable serves central ones only).
  std::vector<Eigen::Vector3f> feature_dirs;
  std::vector<double> feature_dirs_params;
  std::pair<int, int> feature_dirs_size{0, 0};
  std::vector<FeatureScratch> feature_scratch;
  // The view camera's pixel rays, rebuilt when the camera changes.
  detail::RayTable rays;
  // RGBA8 copies of recently used source images, keyed by the image object itself (a weak
  // reference, so the source alone decides what stays in memory).
  struct CachedTexture {
    std::weak_ptr<const image::Image> image;
    const image::Image* address = nullptr;
    std::uint64_t used = 0;
    detail::Texture texture;
  };
  static constexpr std::size_t kTextures = 6;
  std::vector<CachedTexture> textures;
  std::uint64_t clock = 0;

  // The reference stays valid for the frame: the vector never grows past its first reservation
  // (a frame takes three slots of six, and the least recently used one it evicts is never one of
  // them).
  const detail::Texture& TextureOf(const std::shared_ptr<const image::Image>& img) {
    if (textures.capacity() < kTextures) textures.reserve(kTextures);
    ++clock;
    CachedTexture* slot = nullptr;
    for (CachedTexture& c : textures) {
      if (c.address == img.get() && !c.image.expired() && c.image.lock() == img) {
        c.used = clock;
        return c.texture;
      }
    }
    if (textures.size() < kTextures) {
      slot = &textures.emplace_back();
    } else {
      slot = &*std::min_element(
          textures.begin(), textures.end(),
          [](const CachedTexture& a, const CachedTexture& b) { return a.used < b.used; });
    }
    slot->image = img;
    slot->address = img.get();
    slot->used = clock;
    slot->texture.Build(*img);
    return slot->texture;
  }
  detail::BlendRow BlendOf(int ns, const std::shared_ptr<const image::Image>* images,
                           const double* weights);
};

// The blend of `ns` images: their textures and barycentric weights, as floats (the renormalised
// blend where some image does not cover a pixel) and in 1/256 summing to 256 exactly (the
// largest takes the rounding), so a blend of equal texels returns that texel.
detail::BlendRow NovelViewRenderer::Scratch::BlendOf(
    int ns, const std::shared_ptr<const image::Image>* images, const double* weights) {
  detail::BlendRow row;
  row.sources = ns;
  std::uint32_t sum = 0;
  int kmax = 0;
  for (int k = 0; k < ns; ++k) {
    row.weights[k] = static_cast<float>(weights[k]);
    row.textures[k] = &TextureOf(images[k]);
    row.wfix[k] = static_cast<std::uint32_t>(std::lround(weights[k] * 256.0));
    sum += row.wfix[k];
    if (row.wfix[k] > row.wfix[kmax]) kmax = k;
  }
  row.wfix[kmax] = row.wfix[kmax] + 256 - sum;
  return row;
}

NovelViewRenderer::NovelViewRenderer(ImageSource& source, const ProxyGeometry* proxy,
                                     const RendererOptions& o, const FeatureMesh* features)
    : source_(&source),
      proxy_(proxy),
      features_(features),
      options_(o),
      scratch_(std::make_unique<Scratch>()) {}

NovelViewRenderer::~NovelViewRenderer() = default;

Result<std::unique_ptr<NovelViewRenderer>> NovelViewRenderer::Create(ImageSource& source,
                                                                     const ProxyGeometry* proxy,
                                                                     const RendererOptions& options,
                                                                     const FeatureMesh* features) {
  if (Status s = options.Validate(); !s.ok()) return s;
  const auto& nodes = source.nodes();
  if (nodes.empty()) return InvalidArgument("renderer: the image source has no nodes");
  std::unique_ptr<NovelViewRenderer> r(new NovelViewRenderer(source, proxy, options, features));
  std::vector<nav::Sample2> samples;
  samples.reserve(nodes.size());
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const SourceNode& n = nodes[k];
    if (!n.plane_position.allFinite()) {
      return InvalidArgument("renderer: node " + std::to_string(n.id) +
                             " has a non-finite capture-plane position");
    }
    if (!r->node_index_.emplace(n.id, k).second) {
      return InvalidArgument("renderer: node id " + std::to_string(n.id) + " appears twice");
    }
    samples.push_back({n.id, n.plane_position});
  }
  r->delaunay_.insert(samples);
  r->locator_.emplace(r->delaunay_);
  r->pool_ = std::make_unique<BandPool>(options.threads);
  return r;
}

nav::Location NovelViewRenderer::Locate(const geom::Vec2d& p) {
  return locator_->locate(p);
}

Status NovelViewRenderer::Render(const View& view, Method method, image::Image* out,
                                 RenderInfo* info, image::Image* coverage) {
  if (view.camera == nullptr || out == nullptr) {
    return InvalidArgument("render: the view has no camera or no output image");
  }
  if (method == Method::kProxy && proxy_ == nullptr) {
    return InvalidArgument("render: method proxy needs a proxy (the scene has none)");
  }
  if (method == Method::kFeature && features_ == nullptr) {
    return InvalidArgument("render: method feature needs globalized features (soi features)");
  }
  if (!view.T_world_camera.translation().allFinite()) {
    return InvalidArgument("render: the view position is not finite");
  }
  RenderInfo local;
  RenderInfo& ri = info != nullptr ? *info : local;
  ri = RenderInfo{};
  const geom::Vec3d cop = view.T_world_camera.translation();
  ri.location = locator_->locate({cop.x(), cop.y()});
  ri.outside_hull = ri.location.clamped;
  ri.clamp_distance = ri.location.clamp_distance;
  ri.degenerate = ri.location.degenerate;

  // The images and weights: the simplex's (or its largest weight only, for nearest).
  struct Used {
    nav::SampleId id;
    double weight;
    std::shared_ptr<const image::Image> image;
    const SourceNode* node;
  };
  std::vector<Used> used;
  int best = 0;
  for (int k = 1; k < ri.location.size; ++k) {
    if (ri.location.weights[k] > ri.location.weights[best]) best = k;
  }
  for (int k = 0; k < ri.location.size; ++k) {
    if (method == Method::kNearest && k != best) continue;
    if (method != Method::kNearest && !(ri.location.weights[k] > 0)) continue;
    const nav::SampleId id = ri.location.ids[k];
    auto it = node_index_.find(id);
    if (it == node_index_.end()) continue;
    std::shared_ptr<const image::Image> img = source_->Get(id);
    if (img == nullptr || img->format() != image::PixelFormat::kRgb8 ||
        img->width() != source_->camera().width() || img->height() != source_->camera().height()) {
      ++ri.images_missing;
      continue;
    }
    used.push_back({id, method == Method::kNearest ? 1.0 : ri.location.weights[k], std::move(img),
                    &source_->nodes()[it->second]});
  }
  if (Status s = out->Reset(view.camera->width(), view.camera->height(), image::PixelFormat::kRgb8);
      !s.ok()) {
    return s;
  }
  if (coverage != nullptr) {
    if (Status s = coverage->Reset(out->width(), out->height(), image::PixelFormat::kGray8);
        !s.ok()) {
      return s;
    }
  }
  double wsum = 0;
  for (const Used& u : used) wsum += u.weight;
  if (used.empty() || !(wsum > 0)) {
    out->Fill(0);
    if (coverage != nullptr) coverage->Fill(0);
    return Status(StatusCode::kUnavailable,
                  "render: no image of the viewpoint's simplex is in memory");
  }
  ri.images_used = static_cast<int>(used.size());
  for (std::size_t k = 0; k < used.size(); ++k) {
    used[k].weight /= wsum;
    ri.ids[k] = used[k].id;
    ri.weights[k] = used[k].weight;
  }

  if (method == Method::kFeature) {
    const SourceNode* nodes[3] = {nullptr, nullptr, nullptr};
    std::shared_ptr<const image::Image> held[3];
    for (std::size_t k = 0; k < used.size(); ++k) {
      nodes[k] = used[k].node;
      held[k] = used[k].image;
    }
    return RenderFeature(view, static_cast<int>(used.size()), nodes, held, out, ri, coverage);
  }
  // Rotation-only methods put every camera at the origin (the scene at infinity).
  const bool at_infinity = method != Method::kProxy;
  View target = view;
  if (at_infinity) target.T_world_camera = geom::SE3d(view.T_world_camera.rotation(), {0, 0, 0});
  Scratch& sc = *scratch_;
  detail::Grid& g = sc.grid;
  detail::InitGrid(*view.camera, at_infinity ? 8 : options_.warp.grid_step, at_infinity, &g);
  if (!sc.rays.Matches(*view.camera)) sc.rays.Build(*view.camera);
  const detail::RayTable* rays = sc.rays.dirs.empty() ? nullptr : &sc.rays;
  sc.sources.resize(used.size());
  for (std::size_t k = 0; k < used.size(); ++k) {
    View sv{&source_->camera(), used[k].node->T_world_camera};
    if (at_infinity) sv.T_world_camera = geom::SE3d(sv.T_world_camera.rotation(), {0, 0, 0});
    detail::InitSource(g, sv, &sc.sources[k]);
  }
  const ProxyGeometry* proxy = at_infinity ? nullptr : proxy_;
  const WarpOptions& wo = options_.warp;
  const int threads = pool_->threads();
  constexpr int kGridRowsPerTask = 2;
  const int grid_tasks = (g.grid_h + kGridRowsPerTask - 1) / kGridRowsPerTask;
  pool_->Run(grid_tasks, [&](int t, int) {
    const int j0 = t * kGridRowsPerTask, j1 = std::min(j0 + kGridRowsPerTask, g.grid_h);
    detail::CastGridRows(proxy, target, wo, j0, j1, &g, sc.sources, rays);
  });

  constexpr int kCellRowsPerBand = 2;
  const int cells_y = g.cells_y();
  const int bands = (cells_y + kCellRowsPerBand - 1) / kCellRowsPerBand;
  const std::size_t band_pixels =
      static_cast<std::size_t>(kCellRowsPerBand * g.step + 1) * static_cast<std::size_t>(g.width);
  sc.map_x.resize(threads);
  sc.map_y.resize(threads);
  const bool fused = g.step == detail::LinearBlocks::kBlock;
  const int blocks = (g.width + detail::LinearBlocks::kBlock - 1) / detail::LinearBlocks::kBlock;
  const std::size_t band_rows = static_cast<std::size_t>(kCellRowsPerBand * g.step + 1);
  sc.linear.resize(threads);
  sc.linear_params.resize(threads);
  sc.traced.assign(threads, 0);
  sc.covered.assign(threads, 0);
  for (int t = 0; t < threads; ++t) {
    sc.map_x[t].resize(used.size());
    sc.map_y[t].resize(used.size());
    for (std::size_t k = 0; k < used.size(); ++k) {
      sc.map_x[t][k].resize(band_pixels);
      sc.map_y[t][k].resize(band_pixels);
    }
    if (fused) {
      sc.linear[t].resize(band_rows * static_cast<std::size_t>(blocks));
      sc.linear_params[t].resize(band_rows * static_cast<std::size_t>(blocks) * 12);
    }
  }
  const int ns = static_cast<int>(used.size());
  std::shared_ptr<const image::Image> held[3];
  for (int k = 0; k < ns; ++k) held[k] = used[static_cast<std::size_t>(k)].image;
  const detail::BlendRow proto = sc.BlendOf(ns, held, ri.weights.data());
  pool_->Run(bands, [&](int b, int slot) {
    const int j0 = b * kCellRowsPerBand, j1 = std::min(j0 + kCellRowsPerBand, cells_y);
    detail::ClassifyCellRows(wo, j0, j1, &g);
    const int row0 = g.gy(j0), row_end = g.RowEnd(j1 - 1);
    float* mx[3];
    float* my[3];
    for (int k = 0; k < ns; ++k) {
      mx[k] = sc.map_x[slot][k].data();
      my[k] = sc.map_y[slot][k].data();
    }
    detail::LinearBlocks lin;
    if (fused) {
      lin.blocks = blocks;
      lin.linear = sc.linear[slot].data();
      lin.params = sc.linear_params[slot].data();
      std::fill_n(lin.linear, static_cast<std::size_t>(row_end - row0) * blocks, 0);
    }
    sc.traced[slot] += detail::FillBand(
        proxy, target, wo, g, sc.sources, j0, j1, row0, std::span<float* const>(mx, ns),
        std::span<float* const>(my, ns), rays, fused ? &lin : nullptr);
    detail::BlendRow br = proto;
    std::size_t covered = 0;
    for (int y = row0; y < row_end; ++y) {
      const std::size_t off =
          static_cast<std::size_t>(y - row0) * static_cast<std::size_t>(g.width);
      for (int k = 0; k < ns; ++k) {
        br.map_x[k] = mx[k] + off;
        br.map_y[k] = my[k] + off;
      }
      if (fused) {
        const std::size_t rb =
            static_cast<std::size_t>(y - row0) * static_cast<std::size_t>(blocks);
        br.linear = lin.linear + rb;
        br.params = lin.params + rb * 12;
      }
      covered += detail::SampleBlendRow(br, g.width, out->row(y),
                                        coverage != nullptr ? coverage->row(y) : nullptr);
    }
    sc.covered[slot] += covered;
  });
  std::size_t covered = 0;
  for (int t = 0; t < threads; ++t) {
    ri.refined_pixels += sc.traced[t];
    covered += sc.covered[t];
  }
  if (at_infinity) ri.refined_pixels = 0;
  ri.covered_fraction =
      static_cast<double>(covered) / (static_cast<double>(g.width) * static_cast<double>(g.height));
  return Status::Ok();
}

// The feature warp: each image's field over the whole frame (one image per pool task), then
// the same sampling and blending as the other methods, by bands of rows.
Status NovelViewRenderer::RenderFeature(const View& view, int ns, const SourceNode* const* nodes,
                                        const std::shared_ptr<const image::Image>* images,
                                        image::Image* out, RenderInfo& ri, image::Image* coverage) {
  Scratch& sc = *scratch_;
  if (!sc.rays.Matches(*view.camera)) sc.rays.Build(*view.camera);
  const std::vector<Eigen::Vector3f>* dirs = &sc.rays.dirs;
  if (sc.rays.dirs.empty()) {
    // A non-central view camera (a calibrated mirror): its rays' directions, their origins (a
    // few millimetres apart) taken as the centre, which the feature mesh cannot resolve anyway.
    const std::vector<double> params(view.camera->Parameters().begin(),
                                     view.camera->Parameters().end());
    if (sc.feature_dirs_params != params ||
        sc.feature_dirs_size != std::pair(view.camera->width(), view.camera->height())) {
      sc.feature_dirs.assign(static_cast<std::size_t>(view.camera->width()) *
                                 static_cast<std::size_t>(view.camera->height()),
                             Eigen::Vector3f::Constant(detail::kNaN));
      for (int y = 0; y < view.camera->height(); ++y) {
        for (int x = 0; x < view.camera->width(); ++x) {
          camera::Ray ray;
          if (view.camera->Unproject({x, y}, &ray)) {
            sc.feature_dirs[static_cast<std::size_t>(y) *
                                static_cast<std::size_t>(view.camera->width()) +
                            static_cast<std::size_t>(x)] = ray.direction.cast<float>();
          }
        }
      }
      sc.feature_dirs_params = params;
      sc.feature_dirs_size = {view.camera->width(), view.camera->height()};
    }
    dirs = &sc.feature_dirs;
  }
  const int W = view.camera->width(), H = view.camera->height();
  const std::size_t npix = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  for (int k = 0; k < ns; ++k) {
    sc.feature_x[k].resize(npix);
    sc.feature_y[k].resize(npix);
  }
  sc.feature_scratch.resize(static_cast<std::size_t>(pool_->threads()));
  std::vector<View> sources;
  for (int k = 0; k < ns; ++k) sources.push_back({&source_->camera(), nodes[k]->T_world_camera});
  pool_->Run(ns, [&](int k, int slot) {
    if (proxy_ != nullptr) sc.use_feature[k].resize(npix);
    ComputeFeatureField(features_->Of(nodes[k]->id), view, sources[static_cast<std::size_t>(k)],
                        proxy_, *dirs, options_.feature_warp,
                        &sc.feature_scratch[static_cast<std::size_t>(slot)], sc.feature_x[k].data(),
                        sc.feature_y[k].data(), &ri.feature[k],
                        proxy_ != nullptr ? sc.use_feature[k].data() : nullptr);
  });
  // With a proxy, its warp (silhouettes refined per pixel) wherever the features confirm it.
  if (proxy_ != nullptr) {
    const std::vector<WarpField> pf = ComputeWarpFields(*proxy_, view, sources, options_.warp);
    pool_->Run(ns, [&](int k, int) {
      const WarpField& f = pf[static_cast<std::size_t>(k)];
      for (std::size_t i = 0; i < npix; ++i) {
        if (sc.use_feature[k][i] != 0) continue;
        sc.feature_x[k][i] = f.map_x[i];
        sc.feature_y[k][i] = f.map_y[i];
      }
    });
  }
  const detail::BlendRow proto = sc.BlendOf(ns, images, ri.weights.data());
  constexpr int kRowsPerBand = 16;
  const int bands = (H + kRowsPerBand - 1) / kRowsPerBand;
  sc.covered.assign(static_cast<std::size_t>(pool_->threads()), 0);
  pool_->Run(bands, [&](int b, int slot) {
    detail::BlendRow br = proto;
    std::size_t covered = 0;
    for (int y = b * kRowsPerBand; y < std::min(H, (b + 1) * kRowsPerBand); ++y) {
      const std::size_t off = static_cast<std::size_t>(y) * static_cast<std::size_t>(W);
      for (int k = 0; k < ns; ++k) {
        br.map_x[k] = sc.feature_x[k].data() + off;
        br.map_y[k] = sc.feature_y[k].data() + off;
      }
      covered += detail::SampleBlendRow(br, W, out->row(y),
                                        coverage != nullptr ? coverage->row(y) : nullptr);
    }
    sc.covered[static_cast<std::size_t>(slot)] += covered;
  });
  std::size_t covered = 0;
  for (std::size_t c : sc.covered) covered += c;
  ri.covered_fraction = static_cast<double>(covered) / static_cast<double>(npix);
  return Status::Ok();
}

}  // namespace soi::render
