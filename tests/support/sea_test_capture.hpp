// A small capture for the sea tests: gallery frames rendered at a few dozen viewpoints, small
// images, kept in memory, with the CompressInput that reads them.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "soi/common/scene/scene.hpp"
#include "soi/host/sea/sea.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/frames/frame_stream.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::sea::testing {

struct SmallCapture {
  scene::Scene scene;
  camera::CameraSpec spec;
  std::vector<geom::SE3d> poses;
  std::vector<image::Image> images;

  CompressInput Input() const {
    CompressInput in;
    in.camera = spec;
    in.poses = poses;
    for (std::size_t i = 0; i < poses.size(); ++i) in.frame_numbers.push_back(100 + i);
    in.load = [this](std::size_t i) -> Result<image::Image> { return images.at(i); };
    in.proxy = scene.proxy;
    return in;
  }
};

// nx x ny viewpoints `spacing` apart from (x0, y0), camera at eye height, heading 0.
inline SmallCapture RenderGrid(int nx, int ny, double spacing, int size = 64, double x0 = 1.0,
                               double y0 = 1.0) {
  SmallCapture c;
  auto scene = scene::LoadScene(std::filesystem::path(SOI_SCENES_DIR) / "gallery.yaml");
  EXPECT_TRUE(scene.ok()) << scene.status().ToString();
  c.scene = *scene;
  c.spec = camera::NominalParaboloidSpec(size, size);
  auto cam = camera::CreateCameraModel(c.spec);
  auto renderer = sim::SceneRenderer::Create(c.scene);
  EXPECT_TRUE(cam.ok() && renderer.ok());
  const sim::CartGeometry g;
  sim::RenderOptions ro;
  ro.threads = 2;
  sim::RenderedFrame f;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const geom::SE3d pose = sim::CameraPoseOf(g, {x0 + i * spacing, y0 + j * spacing, 0.0});
      EXPECT_TRUE((*renderer)->Render(**cam, pose, ro, &f).ok());
      c.poses.push_back(pose);
      c.images.push_back(f.rgb);
    }
  }
  return c;
}

inline std::string TempPath(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return (std::filesystem::temp_directory_path() /
          (std::string("sea-") + info->test_suite_name() + "-" + info->name() + "-" + name))
      .string();
}

}  // namespace soi::sea::testing
