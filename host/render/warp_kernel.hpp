// The pieces of the proxy warp that the public functions and the renderer share: a feature-point
// grid of one target frame, cast row by row; cells classified as silhouettes or not; and the
// per-pixel source coordinates of a band of rows, for any number of sources at once (the cast
// is shared, the projection is per source). Plain data and functions: a band touches only its
// own rows, so bands run on separate threads without locks.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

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

// One source's projection of the grid.
struct SourceGrid {
  const camera::CameraModel* camera = nullptr;
  geom::SE3d T_camera_world;
  Eigen::Matrix3f R_camera_world;
  Eigen::Vector3f t_camera_world;
  std::vector<float> sx, sy;  // per grid point; NaN where the source does not see it
};

void InitGrid(const camera::CameraModel& target, int step, bool at_infinity, Grid* grid);
void InitSource(const Grid& grid, const View& source, SourceGrid* s);
// Casts grid rows [j0, j1) and projects them into every source.
void CastGridRows(const ProxyGeometry* proxy, const View& target, const WarpOptions& options,
                  int j0, int j1, Grid* grid, std::span<SourceGrid> sources);
// Classifies cell rows [j0, j1) (after every grid row they touch is cast).
void ClassifyCellRows(const WarpOptions& options, int j0, int j1, Grid* grid);
// Fills source coordinates of the pixel rows of cell rows [j0, j1) for every source: map_x[s]
// row r (absolute) at map_x[s] + (r - row0) * width. Returns the pixels traced per pixel.
std::size_t FillBand(const ProxyGeometry* proxy, const View& target, const WarpOptions& options,
                     const Grid& grid, std::span<const SourceGrid> sources, int j0, int j1,
                     int row0, std::span<float* const> map_x, std::span<float* const> map_y);

}  // namespace soi::render::detail
