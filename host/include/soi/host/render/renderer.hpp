// NovelViewRenderer (vis2002 section 7): the viewpoint is projected onto the capture plane, the
// Delaunay triangle of captured images around it located (common navspace), and its three
// images warped to the novel centre of projection and blended with barycentric weights.
//
// Methods, the paper's comparison:
//  - kNearest: the image with the largest weight, only rotated to the output orientation;
//  - kBlend: blending without warping: the three images, each only rotated (as if taken at the
//    novel centre of projection), blended with barycentric weights;
//  - kProxy: the proxy warp (proxy_warp.hpp) of each image, blended;
//  - kFeature: the feature warp (feature_warp.hpp, cga2003 Figure 7c) of each image through the
//    globalized features, blended; needs a FeatureMesh, not a proxy (the proxy, when there is one,
//    gives the fill vertices their depth).
// A pixel that some image does not cover takes the weights of those that do, renormalised.
#pragma once

#include <array>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <unordered_map>
#include <vector>

#include "soi/common/navspace/delaunay2.hpp"
#include "soi/host/render/feature_warp.hpp"
#include "soi/host/render/image_source.hpp"
#include "soi/host/render/proxy_warp.hpp"

namespace soi::render {

enum class Method { kNearest, kBlend, kProxy, kFeature };
const char* MethodName(Method method);
// "nearest", "blend", "proxy", "feature"; InvalidArgument listing them otherwise.
Result<Method> ParseMethod(const std::string& name);

struct RendererOptions {
  int threads = 2;  // worker threads of the renderer's pool (>= 1); the caller's is one of them
  WarpOptions warp;
  FeatureWarpOptions feature_warp;
  // Ok, or InvalidArgument naming the field.
  Status Validate() const;
};

// What a frame was made of.
struct RenderInfo {
  nav::Location location;     // the triangle (or edge / vertex) and its barycentric weights
  bool outside_hull = false;  // the viewpoint was clamped to the capture hull
  double clamp_distance = 0;  // metres
  bool degenerate = false;    // the capture positions are collinear or a single point
  int images_used = 0;        // images blended (of location.size)
  int images_missing = 0;     // images of the simplex not in memory (their weight went to others)
  std::array<nav::SampleId, 3> ids{nav::kNoSample, nav::kNoSample, nav::kNoSample};
  std::array<double, 3> weights{0, 0, 0};      // the weights used (sum 1 over the used images)
  std::size_t refined_pixels = 0;              // silhouette pixels traced per pixel (kProxy)
  std::array<FeatureFieldStats, 3> feature{};  // per image used (kFeature)
  double covered_fraction = 0;                 // output pixels with at least one source
};

// A small pool of worker threads that runs one parallel loop at a time. Thread-safe for one
// caller at a time (Run blocks until every index is done).
class BandPool {
 public:
  explicit BandPool(int threads);
  ~BandPool();
  BandPool(const BandPool&) = delete;
  BandPool& operator=(const BandPool&) = delete;
  // Calls fn(i, slot) for i in [0, n), on the workers and the calling thread; slot (0 ..
  // threads() - 1) names the thread, for per-thread scratch.
  void Run(int n, const std::function<void(int, int)>& fn);
  int threads() const { return static_cast<int>(workers_.size()) + 1; }

 private:
  void Work(int slot);
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_, done_;
  const std::function<void(int, int)>* fn_ = nullptr;
  int n_ = 0, next_ = 0, active_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
};

// Renders novel views from an ImageSource. Bound to one thread at a time (Render uses the
// source's Get and the triangulation's point locator, which walks from the last triangle); it
// owns its worker pool. The source (and the proxy) must outlive it.
class NovelViewRenderer {
 public:
  // The proxy may be null (then kProxy is refused), and so may the features (then kFeature is).
  // InvalidArgument on invalid options or a source without nodes. Both must outlive the renderer.
  static Result<std::unique_ptr<NovelViewRenderer>> Create(ImageSource& source,
                                                           const ProxyGeometry* proxy,
                                                           const RendererOptions& options = {},
                                                           const FeatureMesh* features = nullptr);
  ~NovelViewRenderer();
  NovelViewRenderer(const NovelViewRenderer&) = delete;
  NovelViewRenderer& operator=(const NovelViewRenderer&) = delete;

  // Renders `view` (any camera; its pose's translation is the novel centre of projection) into
  // `out` (kRgb8, the view camera's size). `coverage`, when non-null, becomes a kGray8 mask.
  // InvalidArgument for kProxy without a proxy, kFeature without features, or a null camera;
  // kUnavailable when no image of the simplex is in memory (out is then black).
  Status Render(const View& view, Method method, image::Image* out, RenderInfo* info = nullptr,
                image::Image* coverage = nullptr);

  // Where a viewpoint falls (the triangle and weights Render would use).
  nav::Location Locate(const geom::Vec2d& plane_position);
  const nav::Delaunay2& triangulation() const { return delaunay_; }
  ImageSource& source() { return *source_; }

 private:
  NovelViewRenderer(ImageSource& source, const ProxyGeometry* proxy, const RendererOptions& o,
                    const FeatureMesh* features);
  Status RenderFeature(const View& view, int ns, const SourceNode* const* nodes,
                       const std::shared_ptr<const image::Image>* images, image::Image* out,
                       RenderInfo& ri, image::Image* coverage);
  ImageSource* source_;
  const ProxyGeometry* proxy_;
  const FeatureMesh* features_;
  RendererOptions options_;
  nav::Delaunay2 delaunay_;
  std::optional<nav::Locator2> locator_;
  std::unordered_map<nav::SampleId, std::size_t> node_index_;
  std::unique_ptr<BandPool> pool_;
  // Per-frame scratch, reused.
  struct Scratch;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace soi::render
