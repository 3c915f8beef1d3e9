// Where the viewer's pictures come from. ViewSource is what the shell and the headless mode draw
// with; CaptureViewSource reconstructs planar novel views from a capture dataset with the host's
// NovelViewRenderer (vis2002 section 7: the Delaunay triangle of capture points around the
// viewer, its three images warped through the proxy and blended by barycentric weight) over the
// renderer's dataset image source. Outside the capture hull the renderer clamps the location to
// the hull and the view says so.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/navspace/types.hpp"
#include "soi/common/scene/floor.hpp"
#include "soi/host/viewer/walk_state.hpp"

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
  std::size_t loaded = 0;  // images decoded for this view (cache misses)
  int missing = 0;         // images of the triangle not in memory (the view degraded)
  double covered = 0;      // fraction of pixels some source reached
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
  // Renders the view of `pose` at the eye height, width x height pixels (each in [8, 8192]).
  virtual Result<RenderedView> Render(const ViewerPose& pose, int width, int height) = 0;
  virtual const MapInfo& map() const = 0;
  // Frame indices whose images are in memory now (the cache state).
  virtual std::vector<std::size_t> Resident() const = 0;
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
};

// Not thread-safe (one caller renders at a time; the cache is mutable).
class CaptureViewSource final : public ViewSource {
 public:
  // RUN (a directory with dataset/) or a dataset directory. Errors name the file and field: no
  // camera, an unknown scene, fewer than 3 capture points, a scene without walkable region.
  static Result<std::unique_ptr<CaptureViewSource>> Open(
      const std::filesystem::path& run_or_dataset, const CaptureSourceOptions& options = {});
  ~CaptureViewSource() override;

  Result<RenderedView> Render(const ViewerPose& pose, int width, int height) override;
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

}  // namespace soi::viewer
