// The simulator's truth for scoring: what the scene looks like from any pose, rendered by the
// simulator's own ray tracer. The one door through which host evaluation commands (`soi render
// --truth`, `soi plan-fiducials --verify`) reach the simulator; the production host libraries
// (calibration, sea, prefetch, render, viewer) never link it (docs/architecture.md, Truth).
// An image made here is the reference a result is scored against, never an input to one.
//
// Thread-safety: Create once; Render may be called from several threads at once.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::sim {

class SceneRenderer;

struct TruthSettings {
  int samples_per_pixel = 1;  // 1..256
  int threads = 0;            // 0: one per core
  std::uint64_t seed = 0;
};

struct TruthImage {
  image::Image rgb;                // kRgb8, sRGB-encoded: what a noiseless camera would record
  std::vector<std::uint8_t> seen;  // width * height, row-major: 1 where a surface is seen

  bool Seen(int x, int y) const {
    return seen[static_cast<std::size_t>(y) * static_cast<std::size_t>(rgb.width()) +
                static_cast<std::size_t>(x)] != 0;
  }
};

class TruthRenderer {
 public:
  // Compiles the scene for ray tracing (tens of milliseconds for the built-in scenes).
  static Result<std::unique_ptr<TruthRenderer>> Create(const scene::Scene& scene);
  ~TruthRenderer();
  TruthRenderer(const TruthRenderer&) = delete;
  TruthRenderer& operator=(const TruthRenderer&) = delete;

  // The true image seen by `camera` at `T_world_camera` (resized to the camera's image size).
  Status Render(const camera::CameraModel& camera, const geom::SE3d& T_world_camera,
                const TruthSettings& settings, TruthImage* out) const;

 private:
  explicit TruthRenderer(std::unique_ptr<SceneRenderer> renderer);
  std::unique_ptr<SceneRenderer> renderer_;
};

}  // namespace soi::sim
