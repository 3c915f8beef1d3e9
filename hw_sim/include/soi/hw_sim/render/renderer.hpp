// The simulator's ray-traced camera: renders a scene (common/scene) through any camera model of
// common/camera from any pose, with Embree 3 doing the ray queries.
//
// Shading: procedural diffuse texture, Blinn-Phong highlights, hard shadows from the lights
// (shadow rays; an area light acts as a point at its centre with its power), ambient light and
// one mirror bounce. AprilTag fiducials are drawn as their real codes (tag_pattern.hpp). Output
// is sRGB-encoded RGB8 plus ground truth per pixel: depth (distance along the pixel-centre ray,
// metres) and the id of the surface it sees. docs/renderer.md has the details.
//
// Determinism: every random number is a hash of (seed, pixel, sample, purpose), so a frame
// depends only on its inputs and the seed, never on the thread count or scheduling.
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

// What a pixel sees. Packed into 32 bits in the id buffer: kind in the top 8 bits, index below.
enum class SurfaceKind : std::uint8_t {
  kNone = 0,      // outside the camera's valid region, or the ray escaped
  kWall = 1,      // index = room * kWallsPerRoom + wall (the edge floor[wall] -> floor[wall + 1])
  kFloor = 2,     // index = room
  kCeiling = 3,   // index = room
  kObject = 4,    // index = object index in Scene::objects
  kFiducial = 5,  // index = fiducial index in Scene::fiducials
};

inline constexpr std::uint32_t kWallsPerRoom = 4096;

struct SurfaceId {
  SurfaceKind kind = SurfaceKind::kNone;
  std::uint32_t index = 0;

  std::uint32_t Packed() const {
    return static_cast<std::uint32_t>(kind) << 24 | (index & 0xffffff);
  }
  static SurfaceId Unpack(std::uint32_t v) {
    return {static_cast<SurfaceKind>(v >> 24), v & 0xffffffu};
  }
  static SurfaceId Wall(std::uint32_t room, std::uint32_t wall) {
    return {SurfaceKind::kWall, room * kWallsPerRoom + wall};
  }
  bool operator==(const SurfaceId&) const = default;
};

const char* SurfaceKindName(SurfaceKind kind);

struct RenderOptions {
  // Antialiasing: samples per pixel. 1 samples the pixel centre; more are jittered within the
  // cells of a k x k grid (k = ceil(sqrt(n))) when `stratified`, uniformly otherwise.
  int samples_per_pixel = 1;
  bool stratified = true;
  // Exposure: linear radiance is scaled by gain * shutter before encoding.
  double gain = 1.0;
  double shutter = 1.0;
  // Sensor noise on the exposed linear signal s in [0, 1]: Gaussian with variance
  // read_noise^2 + shot_noise * s (shot-like: grows with the signal).
  double read_noise = 0.0;
  double shot_noise = 0.0;
  // Vignetting: signal scaled by max(0, 1 - vignetting * r^2), r the distance from the image
  // centre over half the smaller image side.
  double vignetting = 0.0;
  std::uint64_t seed = 0;
  // Worker threads; 0 = std::thread::hardware_concurrency().
  int threads = 0;
  // false: only the ground-truth buffers (depth, ids); the RGB image stays black.
  bool shade = true;
  bool mirror_bounce = true;
  bool shadows = true;

  // Ok, or kInvalidArgument naming the field and the accepted range.
  Status Validate() const;
};

struct RenderedFrame {
  image::Image rgb;                // kRgb8, sRGB-encoded
  image::Image depth;              // kGray32F, metres along the ray; 0 where nothing is seen
  std::vector<std::uint32_t> ids;  // width * height, row-major, SurfaceId::Packed()

  SurfaceId IdAt(int x, int y) const {
    return SurfaceId::Unpack(
        ids[static_cast<std::size_t>(y) * static_cast<std::size_t>(rgb.width()) +
            static_cast<std::size_t>(x)]);
  }
  float DepthAt(int x, int y) const { return depth.row_as<float>(y)[x]; }
};

// One surface hit of a world-frame ray: what the renderer's shading starts from. Exposed so that
// tests and later renderers can ask the same questions the image answers.
struct SurfaceHit {
  SurfaceId id;
  double distance = 0;  // along the (unit) ray direction
  geom::Vec3d point;    // world frame
  geom::Vec3d normal;   // unit shading normal, facing the ray
  geom::Vec2d uv;       // surface coordinates (metres) the texture is evaluated at
};

// A scene compiled for ray tracing: Embree device, geometry and the material tables. Built once
// per scene (tens of milliseconds for the built-in ones); immutable afterwards but for a cache of
// the pixel rays of the cameras it rendered last (behind a mutex), so Render and Trace may be
// called from many threads at once. Keeps a copy of the scene.
class SceneRenderer {
 public:
  static Result<std::unique_ptr<SceneRenderer>> Create(const scene::Scene& scene);
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  // Renders `camera` at `T_world_camera` into `frame` (resized to the camera's image size).
  Status Render(const camera::CameraModel& camera, const geom::SE3d& T_world_camera,
                const RenderOptions& options, RenderedFrame* frame) const;

  // The nearest surface along a world ray (unit direction), or nullopt-like false.
  bool Trace(const geom::Vec3d& origin, const geom::Vec3d& direction, SurfaceHit* hit) const;

  const scene::Scene& scene() const;
  // Number of triangles in the ray-tracing geometry (for reports).
  std::size_t TriangleCount() const;

  struct Impl;

 private:
  explicit SceneRenderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace soi::sim
