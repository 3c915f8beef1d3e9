#include <algorithm>
#include <cmath>
#include <list>
#include <numbers>
#include <optional>
#include <sstream>
#include <unordered_set>

#include "planar_view.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/features/features_file.hpp"
#include "soi/host/render/image_source.hpp"
#include "soi/host/render/proxy_warp.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/render/views.hpp"
#include "soi/host/viewer/view_source.hpp"

namespace soi::viewer {
namespace {

// Mirrors the dataset source's least-recently-used cache (same capacity, same order of Get
// calls), so the viewer can show which images are resident and count the decodes; the dataset
// source keeps its cache private.
class TrackingSource final : public render::ImageSource {
 public:
  TrackingSource(std::unique_ptr<render::DatasetSource> inner, std::size_t capacity)
      : inner_(std::move(inner)), capacity_(capacity) {}
  const camera::CameraModel& camera() const override { return inner_->camera(); }
  const std::vector<render::SourceNode>& nodes() const override { return inner_->nodes(); }
  std::shared_ptr<const image::Image> Get(nav::SampleId id) override {
    std::shared_ptr<const image::Image> img = inner_->Get(id);
    if (!img) return img;
    auto it = std::find(lru_.begin(), lru_.end(), id);
    if (it != lru_.end()) {
      lru_.splice(lru_.begin(), lru_, it);
    } else {
      ++loads_;
      lru_.push_front(id);
      while (lru_.size() > capacity_) lru_.pop_back();
    }
    return img;
  }
  std::size_t loads() const { return loads_; }
  std::vector<std::size_t> resident() const { return {lru_.begin(), lru_.end()}; }
  Status last_error() const { return inner_->last_error(); }
  const render::DatasetSource& inner() const { return *inner_; }

 private:
  std::unique_ptr<render::DatasetSource> inner_;
  std::size_t capacity_;
  std::list<std::size_t> lru_;
  std::size_t loads_ = 0;
};

}  // namespace

struct CaptureViewSource::Impl {
  std::filesystem::path dir;
  std::unique_ptr<TrackingSource> images;
  detail::ViewScene world;  // the scene, its floor plan and proxy
  std::unique_ptr<render::NovelViewRenderer> renderer;
  std::optional<render::FeatureMesh> features;  // the feature warp's, when a file was given
  double eye_height = 1.2;
  MapInfo map;
  CaptureSourceOptions options;
};

CaptureViewSource::CaptureViewSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CaptureViewSource::~CaptureViewSource() = default;

Result<std::unique_ptr<CaptureViewSource>> CaptureViewSource::Open(
    const std::filesystem::path& run_or_dataset, const CaptureSourceOptions& options) {
  if (options.cache_images < 3)
    return InvalidArgument("capture source: cache_images must be >= 3 (one triangle)");
  std::filesystem::path dir = run_or_dataset;
  if (std::filesystem::exists(dir / "dataset" / dataset::kMetadataFileName)) dir /= "dataset";
  if (!std::filesystem::exists(dir / dataset::kMetadataFileName)) {
    return NotFound(run_or_dataset.string() + ": neither a capture dataset nor a run (no " +
                    dataset::kMetadataFileName + " in it or in its dataset/)");
  }
  auto impl = std::make_unique<Impl>();
  impl->dir = dir;
  impl->options = options;
  SOI_ASSIGN_OR_RETURN(
      std::unique_ptr<render::DatasetSource> ds,
      render::DatasetSource::Open(dir, render::DatasetPoses{}, options.cache_images));
  if (!options.features.empty()) {
    // The feature warp: its features, and only the images they were found in (the others have
    // none to warp by).
    SOI_ASSIGN_OR_RETURN(const features::FeaturesFile f, features::ReadFeatures(options.features));
    std::unordered_set<nav::SampleId> in_file;
    for (const features::FeaturesFile::Image& im : f.images) in_file.insert(im.id);
    render::DatasetPoses given;
    given.kind = render::DatasetPoses::Kind::kGiven;
    for (const render::SourceNode& n : ds->nodes()) {
      if (in_file.count(n.id) != 0) given.given[static_cast<std::size_t>(n.id)] = n.T_world_camera;
    }
    if (given.given.empty()) {
      return InvalidArgument(options.features.string() + ": none of its " +
                             std::to_string(f.images.size()) + " images is a frame of " +
                             dir.string() + " with a pose");
    }
    SOI_ASSIGN_OR_RETURN(ds, render::DatasetSource::Open(dir, given, options.cache_images));
    impl->features = render::FeatureMesh::From(f.set);
  }
  impl->images = std::make_unique<TrackingSource>(std::move(ds), options.cache_images);

  // The scene: the floor plan (walkable region, walls for the map) and the proxy.
  std::filesystem::path scene_path = options.scene;
  if (scene_path.empty()) {
    const nlohmann::json& fp = impl->images->inner().reader().metadata().floor_plan;
    if (!fp.is_object() || !fp.contains("scene_file") || !fp["scene_file"].is_string()) {
      return NotFound((dir / dataset::kMetadataFileName).string() +
                      ": floor_plan.scene_file: none; name the scene with --scene");
    }
    scene_path = fp["scene_file"].get<std::string>();
  }
  SOI_RETURN_IF_ERROR(detail::LoadViewScene(scene_path, &impl->world));

  const std::vector<render::SourceNode>& nodes = impl->images->nodes();
  if (nodes.size() < 3) {
    return FailedPrecondition(dir.string() + ": " + std::to_string(nodes.size()) +
                              " frames with a pose; the viewer needs at least 3");
  }
  double z_sum = 0;
  std::size_t max_id = 0;
  for (const render::SourceNode& n : nodes) max_id = std::max<std::size_t>(max_id, n.id);
  impl->map.capture_points.assign(max_id + 1, geom::Vec2d(NAN, NAN));
  for (const render::SourceNode& n : nodes) {
    impl->map.capture_points[n.id] = n.plane_position;
    impl->map.bounds.extend(n.plane_position);
    z_sum += n.T_world_camera.translation().z();
  }
  impl->eye_height = z_sum / static_cast<double>(nodes.size());
  impl->map.walls = impl->world.plan->walls();
  render::RendererOptions ro;
  ro.threads = options.threads;
  ro.warp.grid_step = options.grid_step;
  SOI_ASSIGN_OR_RETURN(impl->renderer,
                       render::NovelViewRenderer::Create(
                           *impl->images, impl->world.proxy ? &*impl->world.proxy : nullptr, ro,
                           impl->features ? &*impl->features : nullptr));
  if (impl->renderer->triangulation().degenerate())
    return FailedPrecondition(dir.string() + ": the capture points are collinear; no triangle");
  return std::unique_ptr<CaptureViewSource>(new CaptureViewSource(std::move(impl)));
}

Result<RenderedView> CaptureViewSource::Render(const ViewerPose& pose, int width, int height,
                                               const geom::Vec2d& /*velocity*/) {
  Impl& m = *impl_;
  SOI_ASSIGN_OR_RETURN(
      const detail::PlanarView pv,
      detail::MakePlanarView(pose, width, height, m.images->camera(), m.eye_height));
  const render::View& view = pv.view;
  RenderedView out;
  render::RenderInfo info;
  const std::size_t loads_before = m.images->loads();
  const render::Method method = m.features      ? render::Method::kFeature
                                : m.world.proxy ? render::Method::kProxy
                                                : render::Method::kBlend;
  const Status s = m.renderer->Render(view, method, &out.rgb, &info);
  if (!s.ok()) {
    const Status cause = m.images->last_error();
    return Status(s.code(), s.message() + (cause.ok() ? "" : " (" + cause.ToString() + ")"));
  }
  out.kind = info.location.kind;
  out.clamped = info.outside_hull;
  out.clamp_distance_m = info.clamp_distance;
  out.sources = info.images_used;
  out.missing = info.images_missing;
  for (int i = 0; i < 3; ++i) {
    out.frames[static_cast<std::size_t>(i)] = info.ids[static_cast<std::size_t>(i)];
    out.weights[static_cast<std::size_t>(i)] = info.weights[static_cast<std::size_t>(i)];
  }
  out.loaded = m.images->loads() - loads_before;
  out.covered = info.covered_fraction;
  return out;
}

const MapInfo& CaptureViewSource::map() const {
  return impl_->map;
}

std::vector<std::size_t> CaptureViewSource::Resident() const {
  return impl_->images->resident();
}

bool CaptureViewSource::Walkable(const geom::Vec2d& p) const {
  if (!impl_->world.plan->IsWalkable(p)) return false;
  const nav::Location loc = impl_->renderer->triangulation().locate(p);
  return loc.kind != nav::LocateKind::kEmpty && loc.kind != nav::LocateKind::kOutsideHull;
}

ViewerPose CaptureViewSource::StartPose() const {
  const geom::Vec2d c = impl_->map.bounds.center();
  const std::vector<nav::SampleId> near = impl_->renderer->triangulation().nearest(c, 1);
  const geom::Vec2d q = impl_->map.capture_points.at(near.at(0));
  ViewerPose p;
  p.x = q.x();
  p.y = q.y();
  return p;
}

std::string CaptureViewSource::Describe() const {
  std::ostringstream s;
  s << impl_->dir.string() << ": " << impl_->images->nodes().size() << " captured images of "
    << impl_->world.scene.name << ", eye height " << impl_->eye_height << " m, "
    << (impl_->features
            ? "feature warp (" + std::to_string(impl_->features->features()) + " features)"
        : impl_->world.proxy ? std::string("proxy warp")
                             : std::string("no proxy: blending without warping"));
  return s.str();
}

double CaptureViewSource::eye_height_m() const {
  return impl_->eye_height;
}

}  // namespace soi::viewer
