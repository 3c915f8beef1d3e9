// SeaViewSource: the viewer over a compressed sea through the prefetcher's cut (vis2002 section
// 6: "to display each frame at run-time, the renderer uses the current cut to determine which
// images to use"). The cut renderer (host/prefetch) does the work; this adds what a walk needs
// around it: the scene (walkable region, walls, proxy), the capture hull of every image (not
// only the cached ones, so the viewer may walk where the disk has not caught up yet), the cache
// state of each capture point and the prefetcher's statistics.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <sstream>

#include "planar_view.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/prefetch/prefetch_source.hpp"
#include "soi/host/render/proxy_warp.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/render/views.hpp"
#include "soi/host/serve/publish.hpp"
#include "soi/host/viewer/view_source.hpp"

namespace soi::viewer {

struct SeaViewSource::Impl {
  std::string path;  // the container's path or URL
  bool remote = false;
  SeaSourceOptions options;
  // Declared before what uses them: destroyed after.
  std::unique_ptr<prefetch::PrefetchedSea> sea;
  detail::ViewScene world;  // the scene, its floor plan and proxy
  std::unique_ptr<prefetch::CutRenderer> renderer;
  nav::Delaunay2 hull;  // every captured viewpoint
  MapInfo map;
  double eye_height = 1.2;
  int depth = 0;
  std::uint64_t fetched_before = 0;
};

SeaViewSource::SeaViewSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SeaViewSource::~SeaViewSource() = default;

Result<std::unique_ptr<SeaViewSource>> SeaViewSource::Open(const std::string& location,
                                                           const SeaSourceOptions& options) {
  if (!(options.budget_mb > 0) || !std::isfinite(options.budget_mb))
    return InvalidArgument("sea source: budget_mb must be a finite number > 0");
  if (std::isnan(options.reader_mb_s))
    return InvalidArgument("sea source: reader_mb_s is not a number");
  if (!(options.wait_idle_s >= 0) || !std::isfinite(options.wait_idle_s))
    return InvalidArgument("sea source: wait_idle_s must be a finite number >= 0");
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  SOI_ASSIGN_OR_RETURN(serve::SeaLocation where, serve::OpenSeaLocation(location));
  impl->path = where.container;
  impl->remote = where.remote;
  prefetch::PrefetchedSeaOptions po;
  po.prefetcher.cut.budget_mb = options.budget_mb;
  // Over HTTP the network paces the reads; a disk is modelled at the option's bandwidth.
  po.bytes_per_second = options.reader_mb_s > 0 && !where.remote ? options.reader_mb_s * 1e6 : 0;
  SOI_ASSIGN_OR_RETURN(impl->sea, prefetch::PrefetchedSea::Open(where.source, po));
  const sea::SeaDirectory& dir = impl->sea->directory();
  const std::string& path = impl->path;

  std::filesystem::path scene_path = options.scene;
  if (scene_path.empty()) scene_path = where.scene;
  if (scene_path.empty() && where.remote) {
    return NotFound(location + ": the publication has no scene.yaml; name the scene with --scene");
  }
  if (scene_path.empty()) {
    SOI_ASSIGN_OR_RETURN(scene_path, sea::SceneFile(dir, path));
  }
  SOI_RETURN_IF_ERROR(detail::LoadViewScene(scene_path, &impl->world));

  const std::vector<render::SourceNode>& nodes = impl->sea->all_nodes();
  if (nodes.size() < 3) {
    return FailedPrecondition(path + ": " + std::to_string(nodes.size()) +
                              " images; the viewer needs at least 3");
  }
  impl->map.capture_points.assign(dir.image_count(), geom::Vec2d(NAN, NAN));
  double z_sum = 0;
  std::vector<nav::Sample2> samples;
  for (const render::SourceNode& n : nodes) {
    if (n.id >= impl->map.capture_points.size()) continue;
    impl->map.capture_points[n.id] = n.plane_position;
    impl->map.bounds.extend(n.plane_position);
    z_sum += n.T_world_camera.translation().z();
    samples.push_back({n.id, n.plane_position});
  }
  impl->eye_height = z_sum / static_cast<double>(nodes.size());
  impl->map.walls = impl->world.plan->walls();
  impl->hull.insert(samples);
  if (impl->hull.degenerate())
    return FailedPrecondition(path + ": the capture points are collinear; no triangle");
  impl->depth = prefetch::TreeDepth(dir);

  prefetch::CutRendererOptions co;
  co.renderer.threads = options.threads;
  co.renderer.warp.grid_step = options.grid_step;
  co.wait_idle_s = options.wait_idle_s;
  SOI_ASSIGN_OR_RETURN(impl->renderer,
                       prefetch::CutRenderer::Create(
                           *impl->sea, impl->world.proxy ? &*impl->world.proxy : nullptr, co));
  return std::unique_ptr<SeaViewSource>(new SeaViewSource(std::move(impl)));
}

Result<RenderedView> SeaViewSource::Render(const ViewerPose& pose, int width, int height,
                                           const geom::Vec2d& velocity) {
  Impl& m = *impl_;
  SOI_ASSIGN_OR_RETURN(const detail::PlanarView pv,
                       detail::MakePlanarView(pose, width, height, m.sea->camera(), m.eye_height));
  const render::View& view = pv.view;
  const double yaw = pv.yaw_rad;
  prefetch::ViewerState viewer;
  viewer.position = geom::Vec2d(pose.x, pose.y);
  viewer.velocity = velocity.allFinite() ? velocity : geom::Vec2d::Zero();
  // A planar view looks where the heading points, whichever way the viewer walks.
  viewer.view_direction = yaw;
  RenderedView out;
  render::RenderInfo info;
  const Status s =
      m.renderer->Render(view, m.world.proxy ? render::Method::kProxy : render::Method::kBlend,
                         &out.rgb, &info, viewer);
  const prefetch::CutStats stats = m.sea->prefetcher().stats();
  if (!s.ok()) {
    return Status(s.code(), s.message() + (stats.last_error.empty()
                                               ? ""
                                               : " (last load error: " + stats.last_error + ")"));
  }
  out.kind = info.location.kind;
  out.clamped = info.outside_hull;
  out.clamp_distance_m = info.clamp_distance;
  out.sources = info.images_used;
  out.missing = info.images_missing;
  out.covered = info.covered_fraction;
  const std::vector<prefetch::ImageCutState> states = prefetch::ImageCutStates(*m.sea);
  for (std::size_t i = 0; i < 3; ++i) {
    out.frames[i] = info.ids[i];
    out.weights[i] = info.weights[i];
    if (static_cast<int>(i) < out.sources && info.ids[i] < states.size()) {
      out.levels[i] = states[info.ids[i]].cut_level;
      out.leaf_levels[i] = states[info.ids[i]].leaf_level;
    }
  }
  out.loaded = static_cast<std::size_t>(stats.nodes_fetched - m.fetched_before);
  m.fetched_before = stats.nodes_fetched;
  return out;
}

const MapInfo& SeaViewSource::map() const {
  return impl_->map;
}

std::vector<std::size_t> SeaViewSource::Resident() const {
  std::vector<std::size_t> out;
  const std::vector<prefetch::ImageCutState> states = prefetch::ImageCutStates(*impl_->sea);
  for (std::size_t i = 0; i < states.size(); ++i)
    if (states[i].resident) out.push_back(i);
  return out;
}

std::vector<CacheState> SeaViewSource::CacheStates() const {
  const std::vector<prefetch::ImageCutState> states = prefetch::ImageCutStates(*impl_->sea);
  std::vector<CacheState> out(impl_->map.capture_points.size(), CacheState::kNotLoaded);
  for (std::size_t i = 0; i < states.size() && i < out.size(); ++i) {
    if (states[i].full()) {
      out[i] = CacheState::kFull;
    } else if (states[i].resident) {
      out[i] = CacheState::kCoarser;
    }
  }
  return out;
}

std::optional<PrefetchInfo> SeaViewSource::Prefetch() const {
  const prefetch::CutStats st = impl_->sea->prefetcher().stats();
  PrefetchInfo p;
  p.budget_bytes = static_cast<std::uint64_t>(impl_->options.budget_mb * 1e6);
  p.cached_bytes = st.bytes_cached;
  p.cached_images = st.cached_images;
  p.total_images = impl_->sea->all_nodes().size();
  p.fetch_list = st.fetch_list;
  p.evict_list = st.evict_list;
  p.bytes_read = st.bytes_read;
  p.nodes_fetched = st.nodes_fetched;
  p.nodes_evicted = st.nodes_evicted;
  p.load_errors = st.load_errors;
  p.misses = st.misses;
  p.last_error = st.last_error;
  p.tree_depth = impl_->depth;
  return p;
}

bool SeaViewSource::Walkable(const geom::Vec2d& p) const {
  if (!impl_->world.plan->IsWalkable(p)) return false;
  const nav::Location loc = impl_->hull.locate(p);
  return loc.kind != nav::LocateKind::kEmpty && loc.kind != nav::LocateKind::kOutsideHull;
}

ViewerPose SeaViewSource::StartPose() const {
  const geom::Vec2d c = impl_->map.bounds.center();
  const std::vector<nav::SampleId> near = impl_->hull.nearest(c, 1);
  const geom::Vec2d q = impl_->map.capture_points.at(near.at(0));
  ViewerPose p;
  p.x = q.x();
  p.y = q.y();
  return p;
}

std::string SeaViewSource::Describe() const {
  const sea::SeaDirectory& dir = impl_->sea->directory();
  std::ostringstream s;
  s << impl_->path << ": " << impl_->sea->all_nodes().size() << " images of "
    << impl_->world.scene.name << " in a tree of " << dir.nodes().size() << " nodes, depth "
    << impl_->depth << ", eye height " << impl_->eye_height << " m; the prefetcher's cut in "
    << impl_->options.budget_mb << " MB, reading at ";
  if (impl_->remote) {
    s << "the network's speed (HTTP ranges)";
  } else if (impl_->options.reader_mb_s > 0) {
    s << impl_->options.reader_mb_s << " MB/s";
  } else {
    s << "the disk's speed";
  }
  s << "; " << (impl_->world.proxy ? "proxy warp" : "no proxy: blending without warping");
  return s.str();
}

double SeaViewSource::eye_height_m() const {
  return impl_->eye_height;
}

bool SeaViewSource::WaitIdle(double timeout_s) {
  return impl_->sea->prefetcher().WaitIdle(timeout_s);
}

Result<std::unique_ptr<ViewSource>> OpenViewSource(const std::filesystem::path& input,
                                                   const SourceOptions& options) {
  if (serve::IsSeaLocation(input.string())) {
    SOI_ASSIGN_OR_RETURN(std::unique_ptr<SeaViewSource> s,
                         SeaViewSource::Open(input.string(), options.sea));
    return std::unique_ptr<ViewSource>(std::move(s));
  }
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<CaptureViewSource> c,
                       CaptureViewSource::Open(input, options.capture));
  return std::unique_ptr<ViewSource>(std::move(c));
}

}  // namespace soi::viewer
