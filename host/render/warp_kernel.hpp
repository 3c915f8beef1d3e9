// The pieces of the proxy warp that the public functions and the renderer share: a feature-point
// grid of one target frame, cast row by row; cells classified as silhouettes or not; and the
// per-pixel source coordinates of a band of rows, for any number of sources at once (the cast
// is shared, the projection is per source). Plain data and functions: a band touches only its
// own rows, so bands run on separate threads without locks.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "soi/common/camera/paraboloid.hpp"
#include "soi/host/render/proxy_warp.hpp"

namespace soi::render::detail {

inline constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
// Grid::refined values: interpolated (0), traced per pixel, or per pixel on the corners' plane.
inline constexpr std::uint8_t kTraceCell = 1;
inline constexpr std::uint8_t kPlaneCell = 2;

struct Grid {
  int width = 0, height = 0, step = 1, grid_w = 0, grid_h = 0;
  // Rotation only: the points are world directions (the scene at infinity), nothing is traced.
  bool at_infinity = false;
  std::vector<Eigen::Vector3f> points;  // world frame; NaN where nothing is hit
  std::vector<Eigen::Vector3f> normals;
  std::vector<float> depths;
  std::vector<std::uint8_t> refined;  // per cell, (grid_w - 1) x (grid_h - 1)

  int gx(int i) const { return std::min(i * step, width - 1); }
  int gy(int j) const { return std::min(j * step, height - 1); }
  int cells_x() const { return std::max(grid_w - 1, 1); }
  int cells_y() const { return std::max(grid_h - 1, 1); }
  // Pixel rows owned by cell row j: gy(j) .. RowEnd(j) - 1.
  int RowEnd(int j) const { return j + 1 >= cells_y() ? height : gy(j + 1); }
  int ColEnd(int i) const { return i + 1 >= cells_x() ? width : gx(i + 1); }
};

// The target camera's pixel rays in its own frame (they only rotate and move with the view, so
// one table serves every frame of a walk). Central models only; Matches() compares the model's
// name, size and parameters, not its address. Not thread-safe to Build; Dir() is read-only.
struct RayTable {
  std::string model;
  std::vector<double> params;
  int width = 0, height = 0;
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  std::vector<Eigen::Vector3f> dirs;  // unit, camera frame; NaN where the model has no ray

  bool Matches(const camera::CameraModel& camera) const;
  // False (and the table left empty) for a non-central model.
  bool Build(const camera::CameraModel& camera);
  const Eigen::Vector3f& Dir(int x, int y) const {
    return dirs[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                static_cast<std::size_t>(x)];
  }
};

// A source camera's Project and InImage, inlined for the ideal paraboloid (the capture
// camera's model, projected once per silhouette pixel and source) with the field-angle bound
// computed once instead of per call; the model's own arithmetic in the same order, so the
// pixels are bit-identical. Other models go through the virtual Project. Immutable once set.
struct SourceProjector {
  const camera::CameraModel* camera = nullptr;
  bool paraboloid = false;
  double focal_radius = 0, cx = 0, cy = 0, tmax2 = 0;
  void Set(const camera::CameraModel* c);
  // CameraModel::Project && InImage.
  bool Project(const Eigen::Vector3d& p, double* u, double* v) const {
    if (paraboloid) {
      const double r2 = p[0] * p[0] + p[1] * p[1];
      const double n = std::sqrt(r2 + p[2] * p[2]);
      if (!(n > 0.0)) return false;
      const double denom = n - p[2];
      if (!(denom > 0.0)) return false;
      if (r2 > tmax2 * denom * denom * (1.0 + camera::ParaboloidModel::kRimSlack)) return false;
      const double s = focal_radius / denom;
      *u = cx + s * p[0];
      *v = cy + s * p[1];
    } else {
      Eigen::Vector2d px;
      if (!camera->Project(p, &px)) return false;
      *u = px.x();
      *v = px.y();
    }
    return *u >= -0.5 && *v >= -0.5 && *u <= camera->width() - 0.5 && *v <= camera->height() - 0.5;
  }
};

// One source's projection of the grid.
struct SourceGrid {
  const camera::CameraModel* camera = nullptr;
  SourceProjector projector;
  geom::SE3d T_camera_world;
  Eigen::Matrix3f R_camera_world;
  Eigen::Vector3f t_camera_world;
  std::vector<float> sx, sy;  // per grid point; NaN where the source does not see it
};

// The source pixel of a world point (or direction, at_infinity), or NaN for both.
inline void ProjectInto(const SourceGrid& s, bool at_infinity, const Eigen::Vector3f& p, float* sx,
                        float* sy) {
  *sx = kNaN;
  *sy = kNaN;
  if (!(p.x() == p.x())) return;
  Eigen::Vector3f q = s.R_camera_world * p;
  if (!at_infinity) q += s.t_camera_world;
  double u = 0, v = 0;
  if (!s.projector.Project(q.cast<double>(), &u, &v)) return;
  *sx = static_cast<float>(u);
  *sy = static_cast<float>(v);
}

// ProjectInto of n points. The AVX2 path (paraboloid sources, 8 points at a time in float)
// agrees with the scalar one to float rounding (about 1e-4 pixel); at the field's rim and the
// image's edge a point within that rounding of the bound may fall either way.
void ProjectPointsScalar(const SourceGrid& s, bool at_infinity, const Eigen::Vector3f* p,
                         std::size_t n, float* sx, float* sy);
void ProjectPointsAvx2(const SourceGrid& s, bool at_infinity, const Eigen::Vector3f* p,
                       std::size_t n, float* sx, float* sy);
// The fastest this processor runs.
void ProjectPoints(const SourceGrid& s, bool at_infinity, const Eigen::Vector3f* p, std::size_t n,
                   float* sx, float* sy);

void InitGrid(const camera::CameraModel& target, int step, bool at_infinity, Grid* grid);
// `rays`, when non-null, is the target camera's table (RayTable::Matches) and replaces its
// per-pixel Unproject; silhouette pixels are then cast as Embree ray streams.
void InitSource(const Grid& grid, const View& source, SourceGrid* s);
// Casts grid rows [j0, j1) and projects them into every source.
void CastGridRows(const ProxyGeometry* proxy, const View& target, const WarpOptions& options,
                  int j0, int j1, Grid* grid, std::span<SourceGrid> sources,
                  const RayTable* rays = nullptr);
// Classifies cell rows [j0, j1) (after every grid row they touch is cast).
void ClassifyCellRows(const WarpOptions& options, int j0, int j1, Grid* grid);
// Interpolated cells handed to the sampling pass as start and slope instead of per-pixel
// coordinates (so they are never written out and read back): with a grid step of 8, each
// 8-pixel block of a row that is one such cell seen whole by every source. Per band row r
// (from row0) and block b: linear[r * blocks + b] is 1 for such a block, whose coordinates are
// x = lx + i * dx, y = ly + i * dy (i = 0..7) with params[((r * blocks + b) * 3 + s) * 4 + ..]
// = lx, dx, ly, dy of source s; the maps of those pixels are left unwritten.
struct LinearBlocks {
  static constexpr int kBlock = 8;
  int blocks = 0;  // per row: (width + 7) / 8
  std::uint8_t* linear = nullptr;
  float* params = nullptr;
};

// Fills source coordinates of the pixel rows of cell rows [j0, j1) for every source: map_x[s]
// row r (absolute) at map_x[s] + (r - row0) * width. Returns the pixels traced per pixel.
// With `linear` non-null (and a grid step of 8), blocks of interpolated cells go there instead.
std::size_t FillBand(const ProxyGeometry* proxy, const View& target, const WarpOptions& options,
                     const Grid& grid, std::span<const SourceGrid> sources, int j0, int j1,
                     int row0, std::span<float* const> map_x, std::span<float* const> map_y,
                     const RayTable* rays = nullptr, const LinearBlocks* linear = nullptr);

// A source image for the fused sampling pass: RGBA8 texels in one 32-bit word each, with a
// replicated one-pixel border so a bilinear tap never needs clamping, and kSlack words after
// the last row (the vector path loads 16 texels from a row's first tap). Immutable once built.
struct Texture {
  static constexpr std::size_t kSlack = 16;
  int width = 0, height = 0;  // of the image, without the border
  std::size_t stride = 0;     // texels per padded row (width + 2)
  std::vector<std::uint32_t> texels;
  void Build(const image::Image& rgb8);
};

// Bilinear sample at source pixel (fx, fy) (camera_model.hpp convention: the half-pixel border
// repeats the edge) in 1/128-pixel fixed point, four channels at once in two 16-bit lanes per
// word; false outside (or NaN). Portable integer code, no clamping on the fast path.
inline bool SampleTexture(const Texture& t, float fx, float fy, std::uint32_t* rgba) {
  if (!(fx >= -0.5f && fy >= -0.5f && fx <= static_cast<float>(t.width) - 0.5f &&
        fy <= static_cast<float>(t.height) - 0.5f)) {
    return false;
  }
  // +1: the border column/row; positive, so truncation is the floor.
  const int X = static_cast<int>((fx + 1.0f) * 128.0f), Y = static_cast<int>((fy + 1.0f) * 128.0f);
  const std::uint32_t ax = static_cast<std::uint32_t>(X & 127),
                      ay = static_cast<std::uint32_t>(Y & 127);
  const std::uint32_t* p = t.texels.data() + static_cast<std::size_t>(Y >> 7) * t.stride +
                           static_cast<std::size_t>(X >> 7);
  constexpr std::uint32_t kLo = 0x00ff00ffu, kHalf = 0x00400040u;
  const auto lerp = [](std::uint32_t a, std::uint32_t b, std::uint32_t w) {
    const std::uint32_t rb = (((a & kLo) * (128 - w) + (b & kLo) * w + kHalf) >> 7) & kLo;
    const std::uint32_t ga =
        ((((a >> 8) & kLo) * (128 - w) + ((b >> 8) & kLo) * w + kHalf) >> 7) & kLo;
    return rb | (ga << 8);
  };
  *rgba = lerp(lerp(p[0], p[1], ax), lerp(p[t.stride], p[t.stride + 1], ax), ay);
  return true;
}

}  // namespace soi::render::detail
