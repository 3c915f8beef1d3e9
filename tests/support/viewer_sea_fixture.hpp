// A small compressed sea for the viewer's tests: 6 x 4 gallery viewpoints 0.4 m apart rendered by
// the ray tracer at 128 px (sea_test_capture.hpp), compressed by host/sea with the scene named in
// the container's metadata as `soi compress` names it, and the ray tracer's image of any planar
// view for the accuracy checks.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>

#include "sea_test_capture.hpp"
#include "soi/host/render/views.hpp"
#include "soi/host/viewer/view_source.hpp"

namespace soi::viewer::testing {

namespace fs = std::filesystem;

inline int Shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// Capture points at x 0.8 .. 2.8, y 0.8 .. 2.0 of the gallery's hall.
inline constexpr int kNx = 6, kNy = 4, kSize = 128;
inline constexpr double kSpacing = 0.4, kX0 = 0.8, kY0 = 0.8;
// Decoded RGB8 bytes of one image: what the cut's budget counts.
inline constexpr double kImageMb = kSize * kSize * 3 / 1e6;

struct SeaFixture {
  sea::testing::SmallCapture capture;
  fs::path dir, sea, sea_without_scene;
};

// One folder per test process (ctest runs the tests of a program in parallel processes).
inline SeaFixture* MakeSeaFixture(const std::string& name) {
  auto* f = new SeaFixture;
  f->dir = fs::path(::testing::TempDir()) / (name + "-" + std::to_string(getpid()));
  fs::remove_all(f->dir);
  fs::create_directories(f->dir);
  f->capture = sea::testing::RenderGrid(kNx, kNy, kSpacing, kSize, kX0, kY0);
  sea::CompressInput in = f->capture.Input();
  sea::CompressOptions co;
  co.predictor = sea::PredictorKind::kDifferencing;
  co.tree.levels_per_reference = 3;
  f->sea_without_scene = f->dir / "no-scene.soi";
  auto bare = sea::Compress(in, co, f->sea_without_scene);
  EXPECT_TRUE(bare.ok()) << bare.status().ToString();
  in.source = {{"scene_file", (fs::path(SOI_SCENES_DIR) / "gallery.yaml").string()}};
  f->sea = f->dir / "gallery.soi";
  auto sum = sea::Compress(in, co, f->sea);
  EXPECT_TRUE(sum.ok()) << sum.status().ToString();
  return f;
}

// The ray tracer's picture of the planar view `pose` at eye height `z`.
inline image::Image Truth(const SeaFixture& f, const ViewerPose& pose, double z, int w, int h) {
  render::ViewSpec spec;
  spec.kind = render::ViewKind::kPlanar;
  spec.width = w;
  spec.height = h;
  spec.fov_deg = pose.fov_deg;
  spec.pitch_deg = pose.pitch_deg;
  auto capture = camera::CreateCameraModel(f.capture.spec);
  EXPECT_TRUE(capture.ok());
  auto cam = render::MakeViewCamera(spec, **capture);
  EXPECT_TRUE(cam.ok());
  auto tracer = sim::SceneRenderer::Create(f.capture.scene);
  EXPECT_TRUE(tracer.ok());
  sim::RenderOptions ro;
  ro.threads = 2;
  sim::RenderedFrame frame;
  const geom::SE3d T = render::ViewPose(spec, geom::Vec3d(pose.x, pose.y, z),
                                        pose.yaw_deg * std::numbers::pi / 180.0);
  EXPECT_TRUE((*tracer)->Render(**cam, T, ro, &frame).ok());
  return std::move(frame.rgb);
}

// Mean over the pixels of a box, of |a - b| (both RGB8 of one size) and of a's level.
struct BoxStats {
  double mean_abs_diff = 0, mean_level = 0;
};
inline BoxStats CompareBox(const image::Image& a, const image::Image& b, int x0, int y0, int x1,
                           int y1) {
  BoxStats s;
  long n = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x, ++n) {
      for (int c = 0; c < 3; ++c) {
        const int va = a.row(y)[3 * x + c], vb = b.row(y)[3 * x + c];
        s.mean_abs_diff += std::abs(va - vb);
        s.mean_level += va;
      }
    }
  }
  s.mean_abs_diff /= 3.0 * static_cast<double>(n);
  s.mean_level /= 3.0 * static_cast<double>(n);
  return s;
}

}  // namespace soi::viewer::testing
