// Rendering from the prefetcher's cut (vis2002 section 6: "to display each frame at run-time, the
// renderer uses the current cut to determine which images to use"). Three pieces:
//   PrefetchedSea: a sea container opened for a walkthrough: its directory and decoder, a
//                  bandwidth-limited reader and the Prefetcher whose decode runs the container's
//                  decoder on the fetch threads (a residual against its resident
//                  reference).
//   CutSource:     the renderer's ImageSource over one snapshot of the cut: its nodes are the
//                  images resident at that moment, so the renderer's Delaunay triangle is the
//                  cut's triangle around the viewer (coarser images when the disk falls behind,
//                  never none: graceful degradation).
//   CutRenderer:   a NovelViewRenderer that reports each frame's viewer to the prefetcher and
//                  takes a new snapshot (and triangulation) only when the cut has changed.
// And ImageCutStates: where the cut stands at each captured image (a viewer's map of the cache).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <unordered_map>
#include <vector>

#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/host/prefetch/prefetcher.hpp"
#include "soi/host/render/image_source.hpp"
#include "soi/host/render/renderer.hpp"
#include "soi/host/sea/container.hpp"
#include "soi/host/sea/sea.hpp"

namespace soi::prefetch {

// The decode of a sea node for the cut: a reference alone, a residual against its reference's
// decoded image (handed in by the cut). The image is an image::Image (RGB8, the header's size).
// The directory and decoder must outlive the function; thread-safe (SeaDecoder is).
DecodeFn SeaImageDecoder(const sea::SeaDirectory& directory, const sea::SeaDecoder& decoder);

struct PrefetchedSeaOptions {
  PrefetcherOptions prefetcher;    // cut.budget_mb: decoded images held (default 256 MB)
  double bytes_per_second = 40e6;  // the reader's bandwidth; <= 0: as fast as the disk
};

// Thread-safe as Prefetcher is; the directory, decoder, camera and nodes are immutable.
class PrefetchedSea {
 public:
  // Errors name the file (header, directory, metadata) or the option that is wrong.
  static Result<std::unique_ptr<PrefetchedSea>> Open(const std::filesystem::path& path,
                                                     const PrefetchedSeaOptions& options = {},
                                                     Clock& clock = SteadyClock::Instance());
  // The same over any byte source (a published sea over HTTP: host/serve OpenSeaSource); the
  // container's directory and the prefetcher's blobs are read through it.
  static Result<std::unique_ptr<PrefetchedSea>> Open(std::shared_ptr<sea::ByteSource> source,
                                                     const PrefetchedSeaOptions& options = {},
                                                     Clock& clock = SteadyClock::Instance());
  ~PrefetchedSea();
  const sea::SeaFile& file() const { return *file_; }

  Prefetcher& prefetcher() { return *prefetcher_; }
  const Prefetcher& prefetcher() const { return *prefetcher_; }
  const sea::SeaDirectory& directory() const { return file_->directory(); }
  const sea::SeaDecoder& decoder() const { return *decoder_; }
  const camera::CameraModel& camera() const { return decoder_->camera(); }
  // Every captured image (id = its index in the capture), with its pose and plane position.
  const std::vector<render::SourceNode>& all_nodes() const { return nodes_; }
  // The node of the captured image `id` in all_nodes(), or nullptr.
  const render::SourceNode* node_of(nav::SampleId id) const;

 private:
  PrefetchedSea() = default;
  std::unique_ptr<sea::SeaFile> file_;
  std::unique_ptr<sea::SeaDecoder> decoder_;
  std::unique_ptr<Prefetcher> prefetcher_;
  std::vector<render::SourceNode> nodes_;
  std::unordered_map<nav::SampleId, std::size_t> index_;
};

// Where the cut stands at one captured image's viewpoint. The tree stores each image once, at the
// highest node at its viewpoint; the placeholders below it, down to the image's leaf, say that
// the sampling there is the capture's own. So the image is in memory at full resolution when the
// cut reaches its leaf, in memory at a coarser level when its stored node is cached but the cut
// stops above the leaf (its finer neighbours are not loaded), and not loaded otherwise.
struct ImageCutState {
  bool resident = false;  // the node storing the image is cached (its decoded image in memory)
  int cut_level = -1;     // level of the deepest cached node at the image's viewpoint; -1: none
  int leaf_level = 0;     // level of the image's leaf
  bool full() const { return resident && cut_level >= leaf_level; }
};
// One per captured image (indexed as all_nodes()'s ids), from the cut at this moment.
// Thread-safe (reads the prefetcher's cached nodes under its lock).
std::vector<ImageCutState> ImageCutStates(const PrefetchedSea& sea);
// The deepest level of the container's tree.
int TreeDepth(const sea::SeaDirectory& directory);

// The images of the cut at one moment as an ImageSource. It holds the decoded images it was
// made with, so they stay valid after the prefetcher evicts them (memory beyond the budget is at
// most what was swapped out since the snapshot). Immutable after Take; thread-safe.
class CutSource final : public render::ImageSource {
 public:
  static std::unique_ptr<CutSource> Take(const PrefetchedSea& sea);
  const camera::CameraModel& camera() const override { return sea_->camera(); }
  const std::vector<render::SourceNode>& nodes() const override { return nodes_; }
  std::shared_ptr<const image::Image> Get(nav::SampleId id) override;
  std::uint64_t version() const { return version_; }  // the prefetcher's version() when taken

 private:
  explicit CutSource(const PrefetchedSea& sea) : sea_(&sea) {}
  const PrefetchedSea* sea_;
  std::uint64_t version_ = 0;
  std::vector<render::SourceNode> nodes_;
  std::unordered_map<nav::SampleId, std::shared_ptr<const image::Image>> images_;
};

struct CutRendererOptions {
  render::RendererOptions renderer;
  // > 0: before each frame, wait up to this long for the prefetcher to catch up with the new
  // viewer (offline rendering: every frame from the finest cut there). 0: real time (a walk),
  // the frame uses whatever the cut holds.
  double wait_idle_s = 0;
};

// Bound to one thread at a time, like NovelViewRenderer. The sea (and proxy) must outlive it.
class CutRenderer {
 public:
  static Result<std::unique_ptr<CutRenderer>> Create(PrefetchedSea& sea,
                                                     const render::ProxyGeometry* proxy,
                                                     const CutRendererOptions& options = {});
  // Reports the viewer (the view's centre of projection on the capture plane, `velocity` in m/s
  // for the prediction) to the prefetcher, refreshes the snapshot when the cut changed, and
  // renders from it. Errors as NovelViewRenderer::Render.
  Status Render(const render::View& view, render::Method method, image::Image* out,
                render::RenderInfo* info = nullptr,
                const geom::Vec2d& velocity = geom::Vec2d::Zero());
  // The same with the whole viewer as the prefetcher is to see it (position, velocity, and the
  // view direction of a planar view, which a walk knows and the velocity does not say).
  Status Render(const render::View& view, render::Method method, image::Image* out,
                render::RenderInfo* info, const ViewerState& viewer);
  const CutSource& source() const { return *source_; }
  std::uint64_t snapshots() const { return snapshots_; }  // snapshots taken so far

 private:
  CutRenderer(PrefetchedSea& sea, const render::ProxyGeometry* proxy,
              const CutRendererOptions& options)
      : sea_(sea), proxy_(proxy), options_(options) {}
  Status Refresh();
  PrefetchedSea& sea_;
  const render::ProxyGeometry* proxy_;
  CutRendererOptions options_;
  std::unique_ptr<CutSource> source_;
  std::unique_ptr<render::NovelViewRenderer> renderer_;  // over source_: destroyed first
  std::uint64_t snapshots_ = 0;
};

}  // namespace soi::prefetch
