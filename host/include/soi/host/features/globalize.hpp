// Feature globalization (cga2003 "Image warping" steps 1-3, Figure 4; Aliaga et al., I3D 2003):
// correspondences across the whole sea of images, not only along one tracking path.
//
//  1. Detection: Shi-Tomasi corners (OpenCV goodFeaturesToTrack) in a subset of the images, the
//     sources (a greedy subset at least `source_spacing_m` apart on the capture plane), inside
//     the mirror's valid region.
//  2. Propagation: from each source outward along the edges of the capture points' Delaunay
//     triangulation, on the source's tree of shortest paths (each image reached once from a
//     source: the paths are disjoint), tracking with pyramidal KLT (OpenCV) from an image to its
//     neighbour, checked forward-backward. A track stops when it leaves the valid region, when
//     its forward-backward error exceeds `fb_max_px` (drift), or when its window loses texture
//     (KLT's minimum eigenvalue under `min_eigen`), or when its pixel no longer fits one scene
//     point with its earlier ones through the images' poses (over 2 `max_residual_px` from the
//     point nearest to its rays, once they span half `min_triangulation_deg`: drift, or a
//     corner that slides along an occluding edge), or when its window no longer correlates with
//     the source's (`min_ncc`: a corner made by two surfaces at different depths, a highlight).
//  3. Candidates: two tracks whose observations lie within `epsilon_px` of each other in the same
//     image are potentially the same scene feature; each image where they do is a vote.
//  4. Greedy labelling, best-first (most votes, then closest): union-find over tracks, a merge
//     refused when the two labels would put two different positions in one image (further than
//     2 `epsilon_px` apart: tracks of one point drift apart by up to epsilon each).
//  5. Triangulation of each label from the images' poses through the camera model (linear
//     least squares on the rays, then Gauss-Newton on the pixel residuals with the worst
//     observations dropped while over `max_residual_px`); a label that fails stays a 2-D
//     correspondence (its point NaN).
//
// Thread-safety: Globalize is a free function without shared state; the load callback is called
// from the calling thread only.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"
#include "soi/common/image/image.hpp"
#include "soi/common/navspace/types.hpp"

namespace soi::features {

// One captured image: its node id (the dataset's frame index), its pose and its place on the
// capture plane.
struct FeatureImage {
  nav::SampleId id = nav::kNoSample;
  geom::SE3d T_world_camera;
  geom::Vec2d plane_position = geom::Vec2d::Zero();
};

struct GlobalizeOptions {
  // Step 1.
  double source_spacing_m = 0.30;  // sources at least this far apart (0: every image)
  int features_per_source = 400;   // Shi-Tomasi corners detected per source, at most
  double quality_level = 0.01;     // of the strongest corner's score
  double min_distance_px = 6;      // between two corners of one source
  double rim_margin_px = 6;        // from the edge of the valid region
  // Step 2.
  double radius_m = 1.2;  // propagation stops this far (on the plane) from the source
  int max_hops = 40;      // and after this many steps along Delaunay edges
  int klt_window = 13;    // px, odd
  int klt_levels = 3;     // pyramid levels above the image
  double fb_max_px = 0.5;
  double min_eigen = 2e-4;  // KLT's minimum eigenvalue of the window (normalised by its area)
  // Normalised cross-correlation of a step's window with the source's, at least (-1: off).
  double min_ncc = 0.9;
  // Step 3 and 4.
  double epsilon_px = 1.0;
  // false: no labelling, every track its own feature (single-path KLT, the baseline the paper
  // compares with).
  bool merge = true;
  int min_images = 3;  // a label kept needs observations in this many images
  // Step 5.
  double max_residual_px = 0.4;        // RMS of a triangulated label's pixel residuals
  double min_triangulation_deg = 2.0;  // widest angle between two of its rays, at least
  // Images decoded and held at once (LRU of grey pyramids).
  int cache_images = 256;
  // Ok, or InvalidArgument naming the field.
  Status Validate() const;
};

// One observation of a global feature: the image and the pixel.
struct Observation {
  nav::SampleId image = nav::kNoSample;
  float x = 0, y = 0;
};

struct GlobalFeature {
  std::vector<Observation> observations;  // sorted by image, one per image
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  float residual_px = 0;     // RMS reprojection residual of `point` over its kept observations
  std::uint32_t tracks = 0;  // KLT tracks merged into it
  nav::SampleId source = nav::kNoSample;  // where its first track was detected
  bool triangulated() const { return point.allFinite(); }
};

// Stages' counts and times (for reports: error against run time).
struct GlobalizeStats {
  std::size_t images = 0, sources = 0, detected = 0, tracks = 0, observations = 0;
  std::size_t steps = 0;  // KLT image-to-image steps
  std::size_t stopped_rim = 0, stopped_drift = 0, stopped_texture = 0, stopped_geometry = 0,
              stopped_appearance = 0;
  std::size_t candidate_pairs = 0;  // distinct pairs of tracks with a vote
  std::size_t merges = 0, refused_merges = 0;
  std::size_t labels = 0, triangulated = 0;
  std::size_t decodes = 0;  // images loaded (cache misses)
  double seconds_detect = 0, seconds_track = 0, seconds_label = 0, seconds_triangulate = 0;
};

struct FeatureSet {
  std::vector<GlobalFeature> features;
};

// Loads image `index` (into `images`) as it was captured (kRgb8 or kGray8, the camera's size).
using ImageLoader = std::function<Result<image::Image>(std::size_t index)>;
// Called with (images whose propagation is done, total) as the tracking goes.
using ProgressFn = std::function<void(std::size_t, std::size_t)>;

// Steps 1-5 over `images` (at least two, distinct ids, finite poses). InvalidArgument for bad
// options or images; a load error is returned naming the image.
Result<FeatureSet> Globalize(const camera::CameraModel& camera,
                             std::span<const FeatureImage> images, const ImageLoader& load,
                             const GlobalizeOptions& options = {}, GlobalizeStats* stats = nullptr,
                             const ProgressFn& progress = {});

// Step 5 alone for one feature: observations -> point, residual (NaN point when it fails).
// `poses` by image id through `pose_of`.
void Triangulate(const camera::CameraModel& camera,
                 const std::function<const geom::SE3d*(nav::SampleId)>& pose_of,
                 const GlobalizeOptions& options, GlobalFeature* feature);

}  // namespace soi::features
