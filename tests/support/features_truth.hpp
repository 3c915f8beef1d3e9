// Feature globalization against the simulator's truth: a capture rendered with depth and surface
// ids, and the scores (label precision, correspondences per image pair by viewpoint distance).
// The globalization itself never sees the depth or the ids; they only score.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <unordered_map>
#include <vector>

#include "features_pairs.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/features/globalize.hpp"
#include "soi/host/render/image_source.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::features::testing {

struct TruthCapture {
  scene::Scene scene;
  camera::CameraSpec spec;
  std::unique_ptr<camera::CameraModel> camera;
  std::vector<FeatureImage> images;
  std::vector<sim::RenderedFrame> frames;  // rgb, depth, ids
};

// Rows along x `spacing` apart, `row_spacing` apart in y, from (x0, y0): nx x ny viewpoints,
// camera at the cart's eye height, heading 0; ids 0.. in row order.
inline TruthCapture RenderRows(const std::string& scene_file, int nx, int ny, double spacing,
                               double row_spacing, int size, double x0, double y0) {
  TruthCapture c;
  auto scene = scene::LoadScene(std::filesystem::path(SOI_SCENES_DIR) / scene_file);
  EXPECT_TRUE(scene.ok()) << scene.status().ToString();
  c.scene = *scene;
  c.spec = camera::NominalParaboloidSpec(size, size);
  auto cam = camera::CreateCameraModel(c.spec);
  EXPECT_TRUE(cam.ok());
  c.camera = std::move(*cam);
  auto renderer = sim::SceneRenderer::Create(c.scene);
  EXPECT_TRUE(renderer.ok());
  const sim::CartGeometry g;
  sim::RenderOptions ro;
  ro.threads = 2;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const geom::Vec2d at(x0 + i * spacing, y0 + j * row_spacing);
      FeatureImage im;
      im.id = static_cast<nav::SampleId>(c.images.size());
      im.T_world_camera = sim::CameraPoseOf(g, {at.x(), at.y(), 0.0});
      im.plane_position = at;
      sim::RenderedFrame f;
      EXPECT_TRUE((*renderer)->Render(*c.camera, im.T_world_camera, ro, &f).ok());
      c.images.push_back(im);
      c.frames.push_back(std::move(f));
    }
  }
  return c;
}

// The true world point an observation sees (depth along the pixel's ray), or NaN; (dx, dy)
// takes the depth of a neighbouring pixel (a corner on a silhouette sees either side).
inline Eigen::Vector3d TruePoint(const TruthCapture& c, const Observation& o, int dx = 0,
                                 int dy = 0) {
  const int x = static_cast<int>(std::lround(o.x)) + dx,
            y = static_cast<int>(std::lround(o.y)) + dy;
  const auto& f = c.frames.at(static_cast<std::size_t>(o.image));
  camera::Ray ray;
  if (x < 0 || y < 0 || x >= f.rgb.width() || y >= f.rgb.height() ||
      !c.camera->Unproject({o.x, o.y}, &ray) || !(f.DepthAt(x, y) > 0)) {
    return Eigen::Vector3d::Constant(std::nan(""));
  }
  const geom::SE3d& T = c.images.at(static_cast<std::size_t>(o.image)).T_world_camera;
  return T * (ray.origin + f.DepthAt(x, y) * ray.direction);
}

struct LabelScore {
  std::size_t labels = 0, correct = 0;
  std::size_t scored = 0;  // labels with a true point for every observation's neighbourhood
  double precision() const { return scored == 0 ? 0 : static_cast<double>(correct) / scored; }
};

// A label is one scene point when the true point of one of its observations (or of a pixel next
// to it: a corner on a silhouette), projected with the true poses, lands within `tol_px` of every
// one of its observations.
inline LabelScore ScoreLabels(const TruthCapture& c, const FeatureSet& set, double tol_px = 2.0,
                              bool triangulated_only = false) {
  LabelScore s;
  for (const GlobalFeature& f : set.features) {
    if (triangulated_only && !f.triangulated()) continue;
    ++s.labels;
    // The observation whose true point is the median distance from the others' centroid is a
    // robust reference; simpler and as strict: try each observation's true point, keep the best.
    double best = 1e9;
    const std::size_t every = std::max<std::size_t>(1, f.observations.size() / 5);
    for (std::size_t r = 0; r < f.observations.size(); r += every) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const Eigen::Vector3d X = TruePoint(c, f.observations[r], dx, dy);
          if (!X.allFinite()) continue;
          double worst = 0;
          for (const Observation& o : f.observations) {
            const geom::SE3d& T = c.images.at(static_cast<std::size_t>(o.image)).T_world_camera;
            Eigen::Vector2d px;
            if (!c.camera->Project(T.inverse() * X, &px)) {
              worst = 1e9;
              break;
            }
            worst = std::max(worst, (px - Eigen::Vector2d(o.x, o.y)).norm());
          }
          best = std::min(best, worst);
        }
      }
    }
    if (best >= 1e9) continue;
    ++s.scored;
    s.correct += best <= tol_px ? 1 : 0;
  }
  return s;
}

inline std::vector<double> PairsByDistance(const TruthCapture& c, const FeatureSet& set,
                                           double band, int bands, bool one_path = false) {
  std::vector<geom::Vec2d> at;
  for (const FeatureImage& im : c.images) at.push_back(im.plane_position);
  return features::testing::PairsByDistance(at, set, band, bands, one_path);
}

// The capture's images into a renderer's in-memory source (ids as the capture's).
inline Status AddImages(const TruthCapture& c, render::MemorySource* source) {
  for (std::size_t k = 0; k < c.images.size(); ++k) {
    SOI_RETURN_IF_ERROR(source->Add(c.images[k].id, c.images[k].T_world_camera,
                                    std::make_shared<const image::Image>(c.frames[k].rgb.Clone())));
  }
  return Status::Ok();
}

inline ImageLoader LoaderOf(const TruthCapture& c) {
  return [&c](std::size_t i) -> Result<image::Image> { return c.frames.at(i).rgb.Clone(); };
}

}  // namespace soi::features::testing
