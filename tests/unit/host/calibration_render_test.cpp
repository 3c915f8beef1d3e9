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
#include "soi/host/calibration/image_circle.hpp"
#include "soi/hw_sim/frames/camera_assembly.hpp"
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

// The image circle of the simulator's frames through assembled cameras (the demo's 512 px cart):
// the measured rim is where the true camera's field ends, and a fit whose principal point is off
// (the non-telecentric fit's trade against its tilt) is limited to pixels the frames show lit.
TEST(CalibrationRender, ImageCircleOfRenderedFramesBoundsTheFittedField) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto renderer = sim::SceneRenderer::Create(*scene);
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
  for (std::uint64_t seed : {1u, 2u}) {
    auto spec = sim::AssembledNominalCamera(512, 512, "typical", seed);
    ASSERT_TRUE(spec.ok()) << spec.status().ToString();
    auto cam = camera::CreateCameraModel(*spec);
    ASSERT_TRUE(cam.ok());
    ImageCircleFinder finder(512, 512);
    for (const geom::Vec2d& p : {geom::Vec2d(1.2, 1.2), geom::Vec2d(2.2, 1.8),
                                 geom::Vec2d(1.6, 2.6), geom::Vec2d(2.6, 2.6)}) {
      sim::RenderOptions ro;
      ro.samples_per_pixel = 1;
      ro.threads = 2;
      sim::RenderedFrame frame;
      const SE3d T(SE3d::Quat::Identity(), {p.x(), p.y(), 1.0});
      ASSERT_TRUE((*renderer)->Render(**cam, T, ro, &frame).ok());
      ASSERT_TRUE(finder.Add(frame.rgb.view()).ok());
    }
    const ImageCircle c = finder.Fit();
    ASSERT_TRUE(c.found) << c.why_not;
    // The true field ends at the rim: it reaches less than 1.5 px past the circle,
    camera::CameraSpec truth = *spec;
    auto own = LimitFieldToImageCircle(&truth, c, 512, 512, 0.0);
    ASSERT_TRUE(own.ok()) << own.status().ToString();
    std::printf(
        "seed %llu: circle (%.2f, %.2f) r %.2f px, %.2f px RMS over %d points; the true "
        "field reaches %.2f px past it\n",
        static_cast<unsigned long long>(seed), c.cx, c.cy, c.radius_px, c.rms_px, c.rim_points,
        own->overshoot_px);
    EXPECT_LT(c.rms_px, 0.5);
    EXPECT_LT(own->overshoot_px, 1.5);
    // and the rim is no more than 1.5 px outside the true field's edge: the circle is tight.
    camera::CameraSpec truth_tight = *spec;
    auto tight = LimitFieldToImageCircle(&truth_tight, c, 512, 512, 1.5);
    ASSERT_TRUE(tight.ok());
    EXPECT_TRUE(tight->reduced);
    // A fit 40 px off in cx reaches past the rim; limited, none of its valid pixels is dark in
    // every frame.
    camera::CameraSpec off = *spec;
    off.parameters["cx"] += 40;
    auto l = LimitFieldToImageCircle(&off, c, 512, 512, 2.0);
    ASSERT_TRUE(l.ok()) << l.status().ToString();
    EXPECT_TRUE(l->reduced);
    EXPECT_GT(l->overshoot_px, 30);
    auto limited = camera::CreateCameraModel(off);
    ASSERT_TRUE(limited.ok());
    int valid = 0, outside = 0;
    for (int y = 0; y < 512; ++y) {
      for (int x = 0; x < 512; ++x) {
        if (!(*limited)->IsValid({x, y})) continue;
        ++valid;
        if (std::hypot(x - c.cx, y - c.cy) > c.radius_px - 1) ++outside;
      }
    }
    EXPECT_GT(valid, 100000);
    EXPECT_EQ(outside, 0);
  }
}

}  // namespace
}  // namespace soi::calib
