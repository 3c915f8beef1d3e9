// The synthetic generator against the real pipeline on a handful of frames: the simulator's
// ray-traced image of `gallery` through the true non-telecentric camera, libapriltag on the
// left-right flipped image (as the cart's tracker runs it), corners mapped back. Each detected
// corner k must sit on the generator's projection of CornerInTag(k): the corner order and the
// geometry the calibration tests rely on.
#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "calibration_synthetic.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::calib {
namespace {

TEST(CalibrationRender, DetectedCornersMatchTheGeneratorInOrder) {
  testing::SyntheticOptions o;
  o.scene_file = std::string(SOI_SCENES_DIR) + "/gallery.yaml";
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.frames = 3;
  o.step_m = 1.0;
  o.line_spacing_m = 1.5;
  o.pixel_sigma = 0;
  o.min_footprint_px = 20;  // tags the detector reads reliably
  auto d = testing::MakeSynthetic(o);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  auto scene = scene::LoadScene(o.scene_file);
  ASSERT_TRUE(scene.ok());
  auto renderer = sim::SceneRenderer::Create(*scene);
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
  auto cam = camera::CreateCameraModel(o.true_camera);
  ASSERT_TRUE(cam.ok());

  apriltag_family_t* fam = tag36h11_create();
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family(td, fam);
  td->quad_decimate = 1.0;
  td->nthreads = 2;
  int matched = 0;
  double worst = 0, sum2 = 0;
  int corners = 0;
  for (size_t i = 0; i < d->true_poses.size(); ++i) {
    sim::RenderOptions ro;
    ro.samples_per_pixel = 4;
    ro.threads = 2;
    sim::RenderedFrame frame;
    ASSERT_TRUE((*renderer)->Render(**cam, d->true_poses[i], ro, &frame).ok());
    const int w = frame.rgb.width(), h = frame.rgb.height();
    std::vector<std::uint8_t> gray(static_cast<size_t>(w) * static_cast<size_t>(h));
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::uint8_t* p = frame.rgb.row(y) + 3 * (w - 1 - x);
        gray[static_cast<size_t>(y * w + x)] = static_cast<std::uint8_t>((p[0] + p[1] + p[2]) / 3);
      }
    }
    // Generator corners of this frame by (tag id, corner).
    std::map<std::pair<int, int>, Vec2d> expected;
    for (const Observation& ob : d->problem.observations) {
      if (ob.frame != static_cast<int>(i)) continue;
      expected[{d->problem.fiducials[static_cast<size_t>(ob.fiducial)].id, ob.corner}] = ob.pixel;
    }
    image_u8_t im{w, h, w, gray.data()};
    zarray_t* dets = apriltag_detector_detect(td, &im);
    for (int k = 0; k < zarray_size(dets); ++k) {
      apriltag_detection_t* det = nullptr;
      zarray_get(dets, k, &det);
      if (det->decision_margin < 30 || !expected.count({det->id, 0})) continue;
      for (int c = 0; c < kCornersPerTag; ++c) {
        // libapriltag's pixel centres are at half-integers, ours at integers; x flipped back.
        const Vec2d got(w - 1 - (det->p[c][0] - 0.5), det->p[c][1] - 0.5);
        const double err = (got - expected[{det->id, c}]).norm();
        worst = std::max(worst, err);
        sum2 += err * err;
        ++corners;
        // The detector fits straight lines to edges the mirror bends (20+ px tags here); a wrong
        // corner order would be off by a whole tag edge.
        EXPECT_LT(err, 2.0) << "frame " << i << " tag " << det->id << " corner " << c;
      }
      ++matched;
    }
    apriltag_detections_destroy(dets);
  }
  apriltag_detector_destroy(td);
  tag36h11_destroy(fam);
  std::printf("%d tags matched, corners %.3f px RMS, worst %.3f px from the generator\n", matched,
              corners > 0 ? std::sqrt(sum2 / corners) : 0.0, worst);
  EXPECT_GE(matched, 3);
}

}  // namespace
}  // namespace soi::calib
