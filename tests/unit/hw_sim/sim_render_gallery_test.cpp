// End to end on the built-in gallery: a frame from the walk path, read by libapriltag.
#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::sim {
namespace {

TEST(SimRenderGallery, DetectorFindsTheTagsWhereTheyAre) {
  auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/gallery.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  auto r = SceneRenderer::Create(*s);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  constexpr int kSize = 512;
  auto cam = camera::CreateCameraModel(
      {"paraboloid", 1, kSize, kSize, {{"focal_radius", 256}, {"cx", 255.5}, {"cy", 255.5}}});
  ASSERT_TRUE(cam.ok());
  const geom::Vec2d at = s->walk_path->points[0];
  const geom::SE3d pose = geom::SE3d::Translation({at.x(), at.y(), 1.6});
  RenderOptions opt;
  opt.samples_per_pixel = 4;
  opt.read_noise = 0.004;
  opt.seed = 3;
  RenderedFrame f;
  ASSERT_TRUE((*r)->Render(**cam, pose, opt, &f).ok());
  // Mirror-reversed image: flip left-right for the detector (docs/renderer.md).
  std::vector<std::uint8_t> gray(static_cast<std::size_t>(kSize * kSize));
  for (int y = 0; y < kSize; ++y) {
    for (int x = 0; x < kSize; ++x) {
      const std::uint8_t* p = f.rgb.row(y) + 3 * (kSize - 1 - x);
      gray[static_cast<std::size_t>(y * kSize + x)] =
          static_cast<std::uint8_t>((p[0] + p[1] + p[2]) / 3);
    }
  }
  image_u8_t im{kSize, kSize, kSize, gray.data()};
  apriltag_family_t* fam = tag36h11_create();
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family(td, fam);
  td->quad_decimate = 1.0;
  td->nthreads = 2;
  zarray_t* dets = apriltag_detector_detect(td, &im);
  int found = 0;
  const geom::SE3d cam_from_world = pose.inverse();
  for (int i = 0; i < zarray_size(dets); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(dets, i, &det);
    const scene::Fiducial* truth = nullptr;
    for (const auto& fid : s->fiducials) {
      if (fid.id == det->id) truth = &fid;
    }
    ASSERT_NE(truth, nullptr) << "detected id " << det->id << " is not in the scene";
    geom::Vec2d px;
    ASSERT_TRUE((*cam)->Project(cam_from_world * truth->pose.translation(), &px));
    const geom::Vec2d seen(kSize - 1 - det->c[0], det->c[1]);
    EXPECT_LT((seen - px).norm(), 1.5) << "tag " << det->id;
    ++found;
  }
  std::printf("gallery from (%.1f, %.1f): %d of %zu tags detected\n", at.x(), at.y(), found,
              s->fiducials.size());
  EXPECT_GE(found, 4);  // at half the real resolution; more tags resolve at 1024
  apriltag_detections_destroy(dets);
  apriltag_detector_destroy(td);
  tag36h11_destroy(fam);
}

}  // namespace
}  // namespace soi::sim
