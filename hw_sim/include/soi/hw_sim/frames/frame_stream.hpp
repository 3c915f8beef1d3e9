// soi-sim's camera frame stream (docs/simulator.md "Camera frame stream"): frames rendered from
// the cart's true pose at each capture time into a FrameRing, one FrameNotice per frame for the
// client that owns the camera.
//
// Capture times lie on a grid: t_k = round(k * 1e9 / rate_hz) rounded to the physics tick, so
// each is a time the world reaches exactly. Each due frame asks World::NextFrameFate: stalled
// frames get no sequence number (the camera produced nothing), dropped ones use theirs up (gaps),
// black ones are all zero. A frame due when no slot is free is dropped and counted.
//
// Lockstep: AdvanceWorldTo runs the world to each due time and renders there, on the calling
// thread (the control server's). Real time: StartRealTime starts a render thread that follows
// the world's clock; frames it cannot render before the next one is due are skipped and counted
// as late.
//
// Thread-safe: the owner calls (Claim .. TakeNotices) come from the control server thread; the
// render thread, when there is one, shares the state under the stream's mutex.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/hw_sim/frames/frame_cache.hpp"
#include "soi/hw_sim/render/renderer.hpp"
#include "soi/hw_sim/world/world.hpp"
#include "soi/proto/frame_ring.hpp"

namespace soi::sim {

struct FrameStreamOptions {
  int width = 512;
  int height = 512;
  double rate_hz = 15.0;
  std::uint32_t slots = 4;
  // Empty model: the nominal paraboloid (camera::NominalParaboloidSpec).
  camera::CameraSpec spec;
  // Renderer settings for every frame (gain and shutter come from StartCamera).
  RenderOptions render;
  // What StartCamera's exposure_us / gain of 0 mean (soi-sim --camera-exposure-us, --camera-gain).
  double default_exposure_us = 10000;
  double default_gain = 1;
  // Base of the frame seeds (FrameSeed); default: the world's seed.
  std::optional<std::uint64_t> seed;

  Status Validate() const;
};

struct FrameNotice {
  std::uint32_t slot = 0;
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;
  int width = 0, height = 0;
  RingPixelFormat format = RingPixelFormat::kRgb24;
  double exposure_us = 0, gain = 0;
  bool black = false;
  std::uint64_t seed = 0;
  geom::SE3d camera;  // T_world_camera it was rendered from
};

struct FrameStats {
  std::uint64_t captured = 0, delivered = 0, dropped_ring_full = 0, dropped_fault = 0, black = 0,
                stalled = 0, late = 0, released = 0, garbage = 0;
};

class FrameStream {
 public:
  // `world` and `renderer` must outlive the stream.
  static Result<std::unique_ptr<FrameStream>> Create(World& world, const SceneRenderer& renderer,
                                                     FrameStreamOptions options);
  ~FrameStream();  // stops and joins the render thread
  FrameStream(const FrameStream&) = delete;
  FrameStream& operator=(const FrameStream&) = delete;

  // Real-time worlds: starts the render thread. Idempotent.
  Status StartRealTime();

  // One owner at a time: false when the camera is already claimed.
  bool Claim();
  // The owner went away: stops the stream and frees every slot.
  void Unclaim();
  Status Start(RingPixelFormat format, double exposure_us, double gain);
  void Stop();
  bool streaming() const;
  // Gives slot `slot` back (it must be ready or lent and hold `sequence`).
  Status Release(std::uint32_t slot, std::uint64_t sequence);
  // Lockstep: advances the world to `t_ns`, rendering every frame due on the way. Returns the
  // time reached.
  std::int64_t AdvanceWorldTo(std::int64_t t_ns);
  std::vector<FrameNotice> TakeNotices();
  FrameStats stats() const;
  // One past the sequence of the newest frame announced to the current owner (queued for
  // TakeNotices); 0 before any since it claimed the camera.
  std::uint64_t notice_sequence_end() const;

  const FrameStreamOptions& options() const { return options_; }
  const camera::CameraSpec& spec() const { return options_.spec; }
  int ring_fd() const { return ring_.fd(); }
  std::size_t ring_bytes() const { return static_cast<std::size_t>(ring_.header().total_bytes); }
  // Capture time of grid frame k.
  std::int64_t FrameTimeNs(std::int64_t k) const;
  // The renderer seed of grid frame k: a frame's noise depends on its capture time only.
  std::uint64_t FrameSeed(std::int64_t k) const;
  // T_world_camera at `t_ns`: the script's pose in a scripted world, else World::TruthAt.
  geom::SE3d CameraPoseAt(std::int64_t t_ns) const;

  // Scripted worlds only, before serving: renders every grid frame from k = 1 to the script's
  // end at the default exposure and gain into a cache (memory within `memory_budget` bytes, or
  // a file-backed mapping in `dir`), with progress on `progress`. Frames due then come from the
  // cache (one copy into the ring) when their exposure and gain are the defaults; any other
  // frame is rendered live, which gives the same pixels.
  Status RenderAhead(std::size_t memory_budget, const std::optional<std::filesystem::path>& dir,
                     ProgressOutput progress = ProgressOutput::Stderr());
  bool render_ahead() const { return cache_.count() > 0; }
  std::size_t cached_frames() const { return cache_.count(); }
  // Frames served from the cache so far.
  std::uint64_t cache_hits() const;

 private:
  FrameStream(World& world, const SceneRenderer& renderer, FrameStreamOptions options,
              std::unique_ptr<camera::CameraModel> model, FrameRingMapping ring);
  // Renders (or drops) grid frame k at its time; the world must have reached it.
  void Capture(std::int64_t k);
  void RenderLoop();
  // First grid index due strictly after `t_ns`.
  std::int64_t NextIndexAfter(std::int64_t t_ns) const;
  // Renders grid frame k at `pose` into `frame`.
  Status RenderGrid(std::int64_t k, const geom::SE3d& pose, double exposure_us, double gain,
                    RenderedFrame* frame) const;

  World& world_;
  const SceneRenderer& renderer_;
  FrameStreamOptions options_;
  std::unique_ptr<camera::CameraModel> model_;
  FrameRingMapping ring_;
  FrameCache cache_;  // grid frames 1..count, written by RenderAhead before serving

  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool claimed_ = false;
  bool streaming_ = false;
  bool stop_thread_ = false;
  std::uint64_t generation_ = 0;  // bumped by Start/Stop: a frame rendered across it is void
  std::int64_t next_k_ = 1;
  std::uint64_t next_sequence_ = 0;
  RingPixelFormat format_ = RingPixelFormat::kRgb24;
  double exposure_us_ = 10000, gain_ = 1;
  std::vector<FrameNotice> notices_;
  std::uint64_t notice_sequence_end_ = 0;
  FrameStats stats_;
  std::uint64_t cache_hits_ = 0;
  std::thread thread_;
};

}  // namespace soi::sim
