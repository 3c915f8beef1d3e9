// The proxy warp (vis2002 section 7): a captured image is warped to a novel centre of
// projection through 3-D feature points on the scene's polygonal proxy. Target-view rays are
// cast through a grid of pixels onto the proxy; the hit points, projected into the source view,
// are the source coordinates of those pixels, and the coordinates in between are interpolated.
// Where a grid cell straddles a silhouette (its corners hit different proxy surfaces, depths
// jump, a corner misses) the cell is refined per pixel so that edges are not smeared.
//
// Every pose is T_world_camera (geometry/transform.hpp); cameras are any common/camera model,
// so the same code warps omnidirectional, cylindrical and planar views.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/raytrace/proxy_geometry.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::render {

// The proxy's ray queries are common's (soi/common/raytrace/proxy_geometry.hpp): the warp
// speaks of them as its own.
using raytrace::ProxyGeometry;
using raytrace::ProxyHit;

// One camera: its model and pose.
struct View {
  const camera::CameraModel* camera = nullptr;
  geom::SE3d T_world_camera;
};

struct WarpOptions {
  int grid_step = 8;        // feature points every grid_step target pixels (>= 1)
  geom::SE3d proxy_offset;  // rigid correction of the proxy's registration (identity = none);
                            // the compressor optimises it per residual
  // A cell is a silhouette (refined per pixel) when one of its corners misses the proxy, lies off
  // the plane of another corner's surface by more than `max_offset_ratio` of its depth (a depth
  // jump), or sees a surface whose normal differs by more than `max_normal_angle_deg`.
  double max_offset_ratio = 0.01;
  double max_normal_angle_deg = 10.0;
  // Such a cell with all four corners on the proxy is still interpolated when probes at its
  // centre and edge midpoints, traced and projected into every source, land within this many
  // source pixels of the interpolated coordinates (the parallax across the edge is too small
  // to show: a crease, or a depth jump seen from nearby sources). 0 refines every such cell.
  double max_interpolation_error_px = 0.5;
  // Ok, or InvalidArgument naming the field.
  Status Validate() const;
};

// For each pixel of the target view, the source pixel to sample (NaN where the proxy is not hit
// or the source camera does not see the point). Row-major, width * height entries each.
struct WarpField {
  int width = 0, height = 0;
  std::vector<float> map_x, map_y;
  // Pixels refined per pixel (silhouette cells), for reports.
  std::size_t refined_pixels = 0;
  bool valid(int x, int y) const {
    const float v = map_x[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                          static_cast<std::size_t>(x)];
    return v == v;
  }
};

// Throws std::invalid_argument on a null camera or invalid options.
WarpField ComputeWarpField(const ProxyGeometry& proxy, const View& target, const View& source,
                           const WarpOptions& options);

// The fields of several sources of one target: the target's rays are cast once and projected
// into each source (what a renderer does for the three images of a triangle).
std::vector<WarpField> ComputeWarpFields(const ProxyGeometry& proxy, const View& target,
                                         const std::vector<View>& sources,
                                         const WarpOptions& options);

// The field of a warp that only rotates: each target ray, as a direction, looked up in the
// source (the source as if taken at the target's centre of projection; "blending without
// warping" of the paper's comparison).
WarpField ComputeRotationField(const View& target, const View& source);

// Samples `source` (RGB8) through `field` with bilinear interpolation into `out` (RGB8, field's
// size); pixels without a source stay black. With `coverage` non-null it becomes a kGray8 mask
// (255 where a source was sampled). Throws std::invalid_argument on a non-RGB8 source.
void ApplyWarp(const image::Image& source, const WarpField& field, image::Image& out,
               image::Image* coverage = nullptr);

}  // namespace soi::render
