// Where the viewer's pictures come from. ViewSource is what the shell and the headless mode draw
// with. Both sources reconstruct planar novel views with the host's NovelViewRenderer (vis2002
// section 7: the Delaunay triangle of capture points around the viewer, its three images warped
// through the proxy and blended by barycentric weight):
//   CaptureViewSource: over a capture dataset's images (a least-recently-used cache);
//   SeaViewSource:     over a compressed sea (SEA.soi) through the prefetcher's cut (section 6):
//                      each frame tells the prefetcher where the viewer is, how it moves and
//                      where it looks, and draws from the images the cut holds at that moment.
// Outside the capture hull the renderer clamps the location to the hull and the view says so.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/navspace/types.hpp"
#include "soi/common/scene/floor.hpp"
#include "soi/host/viewer/walk_state.hpp"

namespace soi::sea {
class SeaDirectory;
}  // namespace soi::sea

namespace soi::viewer {

// One reconstructed view and how it was made.
struct RenderedView {
  image::Image rgb;  // kRgb8, the requested size
  nav::LocateKind kind = nav::LocateKind::kEmpty;
  bool clamped = false;                 // the viewer is outside the capture hull
  double clamp_distance_m = 0;          // how far the location was moved onto the hull
  int sources = 0;                      // images blended (ids/weights [0, sources))
  std::array<std::size_t, 3> frames{};  // dataset frame indices
  std::array<double, 3> weights{};
  std::size_t loaded = 0;  // images decoded for this view (cache misses; the sea: fetched since
                           // the previous frame)
  int missing = 0;         // images of the triangle not in memory (the view degraded)
  double covered = 0;      // fraction of pixels some source reached
  // The sea: the tree level of the cut at each used image's viewpoint (-1: not known), and the
  // level of that image's leaf (the capture's own sampling).
  std::array<int, 3> levels{-1, -1, -1};
  std::array<int, 3> leaf_levels{-1, -1, -1};
};

// What the mini-map shows of each capture point's image.
enum class CacheState : std::uint8_t {
  kNotLoaded,  // not in memory
  kCoarser,    // in memory, standing for a coarser level of the tree (the cut stops above it)
  kFull,       // in memory at full resolution (the cut reaches the capture's own sampling)
};

// The prefetcher's state for the overlay (a source that has one).
struct PrefetchInfo {
  std::uint64_t budget_bytes = 0, cached_bytes = 0;
  std::size_t cached_images = 0, total_images = 0;
  std::size_t fetch_list = 0, evict_list = 0;
  std::uint64_t bytes_read = 0, nodes_fetched = 0, nodes_evicted = 0, load_errors = 0;
  std::uint64_t misses = 0;  // frames for which the cut held no triangle around the viewer
  std::string last_error;    // the latest load error, naming the node
  int tree_depth = 0;
};

// What the mini-map draws.
struct MapInfo {
  std::vector<geom::Vec2d> capture_points;  // by dataset frame index
  std::vector<scene::Segment> walls;
  Eigen::AlignedBox2d bounds;
};

// A source of novel views. Implementations say whether they are thread-safe.
class ViewSource {
 public:
  virtual ~ViewSource() = default;
  // Renders the view of `pose` at the eye height, width x height pixels (each in [8, 8192]);
  // `velocity` (m/s on the capture plane) is how the viewer moves, for a source that predicts.
  virtual Result<RenderedView> Render(const ViewerPose& pose, int width, int height,
                                      const geom::Vec2d& velocity) = 0;
  Result<RenderedView> Render(const ViewerPose& pose, int width, int height) {
    return Render(pose, width, height, geom::Vec2d::Zero());
  }
  virtual const MapInfo& map() const = 0;
  // Frame indices whose images are in memory now (the cache state).
  virtual std::vector<std::size_t> Resident() const = 0;
  // Per capture point (map().capture_points' index): the cache state. By default, from
  // Resident(): in memory at full resolution or not loaded.
  virtual std::vector<CacheState> CacheStates() const {
    std::vector<CacheState> out(map().capture_points.size(), CacheState::kNotLoaded);
    for (std::size_t i : Resident())
      if (i < out.size()) out[i] = CacheState::kFull;
    return out;
  }
  // The prefetcher's state, for a source that has one.
  virtual std::optional<PrefetchInfo> Prefetch() const { return std::nullopt; }
  // Whether the viewer may stand at p (walkable and inside the capture hull).
  virtual bool Walkable(const geom::Vec2d& p) const = 0;
  // A sensible first pose: the capture point nearest the hull's centroid.
  virtual ViewerPose StartPose() const = 0;
  virtual std::string Describe() const = 0;
};

struct CaptureSourceOptions {
  std::filesystem::path scene;    // overrides the dataset's floor_plan.scene_file when set
  std::size_t cache_images = 24;  // decoded images kept (least recently used go first)
  int grid_step = 8;              // proxy warp's feature-point spacing
  int threads = 2;                // renderer threads
  // A features file of the dataset (soi features): the feature warp (docs/features.md), from the
  // images the features were found in.
  std::filesystem::path features;
};

// Not thread-safe (one caller renders at a time; the cache is mutable).
class CaptureViewSource final : public ViewSource {
 public:
  // RUN (a directory with dataset/) or a dataset directory. Errors name the file and field: no
  // camera, an unknown scene, fewer than 3 capture points, a scene without walkable region.
  static Result<std::unique_ptr<CaptureViewSource>> Open(
      const std::filesystem::path& run_or_dataset, const CaptureSourceOptions& options = {});
  ~CaptureViewSource() override;

  using ViewSource::Render;
  Result<RenderedView> Render(const ViewerPose& pose, int width, int height,
                              const geom::Vec2d& velocity) override;
  const MapInfo& map() const override;
  std::vector<std::size_t> Resident() const override;
  bool Walkable(const geom::Vec2d& p) const override;
  ViewerPose StartPose() const override;
  std::string Describe() const override;

  double eye_height_m() const;

  struct Impl;

 private:
  explicit CaptureViewSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct SeaSourceOptions {
  // The scene (floor plan for the walkable region and the map, proxy for the warp); empty: the
  // container's metadata source.scene_file (as `soi compress` wrote it; a relative name is tried
  // beside the container too).
  std::filesystem::path scene;
  double budget_mb = 256;   // the cut's memory for decoded images (1 MB = 1e6 bytes)
  double reader_mb_s = 40;  // the reader's bandwidth; <= 0: as fast as the disk
  // > 0: each frame waits up to this long for the prefetcher to catch up with the viewer
  // (headless and scripted runs: reproducible frames from the cut that has caught up); 0: real
  // time, each frame draws from whatever the cut holds.
  double wait_idle_s = 0;
  int grid_step = 8;  // proxy warp's feature-point spacing
  int threads = 2;    // renderer threads
};

// Not thread-safe (one caller renders at a time); the prefetcher it owns runs its own thread.
class SeaViewSource final : public ViewSource {
 public:
  // Errors name the file and field: a broken container (header, directory, metadata), no scene
  // (metadata source.scene_file missing: --scene), a scene without walkable region, fewer than 3
  // images, an invalid option.
  // `sea`: a container, a published directory, or a URL of either (host/serve
  // OpenSeaLocation); a publication's scene.yaml is the scene unless options.scene names one.
  static Result<std::unique_ptr<SeaViewSource>> Open(const std::string& sea,
                                                     const SeaSourceOptions& options = {});
  ~SeaViewSource() override;

  using ViewSource::Render;
  Result<RenderedView> Render(const ViewerPose& pose, int width, int height,
                              const geom::Vec2d& velocity) override;
  const MapInfo& map() const override;
  std::vector<std::size_t> Resident() const override;
  std::vector<CacheState> CacheStates() const override;
  std::optional<PrefetchInfo> Prefetch() const override;
  bool Walkable(const geom::Vec2d& p) const override;
  ViewerPose StartPose() const override;
  std::string Describe() const override;

  double eye_height_m() const;
  // Blocks until the prefetcher has nothing more worth loading for the last viewer (or timeout);
  // true when idle.
  bool WaitIdle(double timeout_s);

  struct Impl;

 private:
  explicit SeaViewSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The source for `soi walk INPUT`: a sea (a container file, a published directory with sea.json,
// an http(s) URL), else a run or a capture dataset.
struct SourceOptions {
  CaptureSourceOptions capture;
  SeaSourceOptions sea;
};
Result<std::unique_ptr<ViewSource>> OpenViewSource(const std::filesystem::path& input,
                                                   const SourceOptions& options);

}  // namespace soi::viewer
