// The feature warp (cga2003 Figure 7c): a captured image morphed to a novel centre of projection
// through the globalized features it saw (host/features). The image's triangulated features are
// projected into the novel view and triangulated there (Delaunay in the view); each triangle maps
// the view's pixels to the source's by the barycentric combination of its corners' source pixels
// (affine), or, where the source's omnidirectional mapping bends more than
// `max_affine_error_px` inside the triangle, split in four through the source camera (from the
// barycentric 3-D points) until it does not, down to 1/32 of its size. Where features are sparse
// (textureless walls) fill vertices on a grid take their depth from the proxy when there is one, or
// else from the nearest features' depths (the warp needs no proxy). With a proxy, each feature is
// checked against it: `use_feature` marks the pixels of triangles with a feature the proxy
// contradicts (the proxy is off there, or misses an object); elsewhere the caller may take the
// proxy warp's finer field (its silhouettes are refined per pixel; a feature mesh interpolates
// across them).
//
// Thread-safety: a FeatureMesh is immutable after From (any thread may read it);
// ComputeFeatureField writes only its outputs and the caller's scratch.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <unordered_map>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/navspace/delaunay2.hpp"
#include "soi/host/features/globalize.hpp"
#include "soi/host/render/proxy_warp.hpp"

namespace soi::render {

struct FeatureWarpOptions {
  int fill_step_px = 16;  // fill-vertex grid (target pixels), where no feature is near
  // With a proxy: a feature agrees with it when the proxy puts the feature's source pixel within
  // this many pixels of where the feature was observed.
  double proxy_agreement_px = 2.0;
  double max_affine_error_px = 0.5;  // a triangle's affine map may err this much, else split
  // Ok, or InvalidArgument naming the field.
  Status Validate() const;
};

// Per image, the triangulated features it saw: world point and the image's pixel.
class FeatureMesh {
 public:
  struct Vertex {
    Eigen::Vector3f point;  // world frame
    float x, y;             // the source image's pixel
  };
  // Features without a point (2-D correspondences) are left out.
  static FeatureMesh From(const features::FeatureSet& set);
  std::span<const Vertex> Of(nav::SampleId image) const;
  std::size_t images() const { return by_image_.size(); }
  std::size_t features() const { return features_; }

 private:
  std::unordered_map<nav::SampleId, std::vector<Vertex>> by_image_;
  std::size_t features_ = 0;
};

// What one field was made of.
struct FeatureFieldStats {
  int feature_vertices = 0;  // features of the source projected into the view
  int fill_vertices = 0;     // grid vertices added where features are sparse
  int triangles = 0;
  int per_pixel_triangles = 0;  // bent: subdivided through the source camera
  int contradicted = 0;         // feature vertices the proxy contradicts
};

// Reused memory of ComputeFeatureField (one per thread).
struct FeatureScratch {
  std::vector<Eigen::Vector2f> q;          // vertex in the view
  std::vector<Eigen::Vector3f> point;      // vertex in the world
  std::vector<Eigen::Vector2f> src;        // vertex in the source (NaN: not seen)
  std::vector<float> depth;                // vertex distance from the view's centre
  std::vector<std::uint8_t> contradicted;  // vertex: a feature the proxy contradicts
  std::vector<Eigen::Vector2f> projected;  // vertex: its point projected into the source
  std::vector<nav::Sample2> samples;       // the vertices for the view's triangulation
  std::vector<float> sorted;               // depths being searched or sorted
  std::vector<std::uint8_t> valid;         // pixel: the view has a ray (of valid_for's table)
  const Eigen::Vector3f* valid_for = nullptr;
  std::vector<std::vector<int>> bins;  // feature vertices per fill cell
};

// The source pixel of each target pixel (NaN where no triangle covers it, where the target
// camera has no ray, or where the source does not see the point) into map_x / map_y (target
// width x height, row-major). `target_dirs` are the target camera's unit rays in its own frame
// (NaN where it has none), width x height; `proxy` may be null. `use_feature` (may be null; width
// x height) becomes 1 where a triangle with a contradicted feature covers the pixel, else 0.
void ComputeFeatureField(std::span<const FeatureMesh::Vertex> vertices, const View& target,
                         const View& source, const ProxyGeometry* proxy,
                         std::span<const Eigen::Vector3f> target_dirs,
                         const FeatureWarpOptions& options, FeatureScratch* scratch, float* map_x,
                         float* map_y, FeatureFieldStats* stats = nullptr,
                         std::uint8_t* use_feature = nullptr);

}  // namespace soi::render
