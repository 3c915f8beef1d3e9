// The cart's Localizer in-process on frames the simulator renders: the office's surveyed map (not
// the scene's tags), a paraboloid camera, a straight drive with the wheel angles fed to the
// odometry history as the drive would report them. The first fix comes from full-frame
// acquisition with no prior; after it the live pose follows the truth within the survey's
// accuracy, and the pose at a frame's stamp is what the dataset record gets.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "soi/cart/daemon/localizer.hpp"
#include "soi/common/camera/camera_model.hpp"
#include "soi/common/fiducial/survey.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::cart::daemon {
namespace {

Result<std::unique_ptr<camera::CameraModel>> Paraboloid(int size) {
  return camera::CreateCameraModel(
      {"paraboloid",
       1,
       size,
       size,
       {{"focal_radius", 0.5 * size}, {"cx", 0.5 * (size - 1)}, {"cy", 0.5 * (size - 1)}}});
}

TEST(LocalizerInProcess, FirstFixFromAFullFrameThenFollowsTheDrive) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto survey = fiducial::LoadFiducialSurvey(std::string(SOI_SCENES_DIR) + "/office-survey.yaml");
  ASSERT_TRUE(survey.ok()) << survey.status().ToString();
  auto map = survey->Map();
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  const int size = 512;
  auto cam = Paraboloid(size);
  ASSERT_TRUE(cam.ok());
  auto renderer = sim::SceneRenderer::Create(*scene);
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();

  const sim::CartGeometry geo;
  LocalizerOptions lo;
  lo.wheel_diameter_m = geo.wheel_diameter_m;
  lo.track_width_m = geo.track_width_m;
  lo.filter.T_cart_camera = geom::SE3d::Translation(geo.camera_offset_m);
  lo.filter.odometry.wheel_diameter_m = geo.wheel_diameter_m;
  lo.filter.odometry.track_width_m = geo.track_width_m;
  OdometryHistory odometry;
  auto localizer = Localizer::Create(*scene, std::move(*map), **cam, lo, odometry);
  ASSERT_TRUE(localizer.ok()) << localizer.status().ToString();

  // 1.2 m east along y = 1.5 at 0.3 m/s, a frame every 0.1 s (3 cm apart).
  const double r = 0.5 * geo.wheel_diameter_m;
  int fixes = 0;
  double worst_after_fix_m = 0;
  for (int k = 0; k <= 40; ++k) {
    const std::int64_t stamp = 1'000'000'000 + std::int64_t{k} * 100'000'000;
    const geom::SE2d truth{1.4 + 0.03 * k, 1.5, 0.0};
    const double wheel = (truth.x - 1.4) / r;
    odometry.Add({stamp, wheel, wheel, 0, 0});
    sim::RenderedFrame frame;
    ASSERT_TRUE((*renderer)->Render(**cam, sim::CameraPoseOf(geo, truth), {}, &frame).ok());
    image::Image gray(size, size, image::PixelFormat::kGray8);
    cv::Mat gray_mat = gray.AsMat();
    cv::cvtColor(frame.rgb.AsMat(), gray_mat, cv::COLOR_RGB2GRAY);
    capture::FrameView view{gray.view(), static_cast<std::uint64_t>(k), stamp, {}};
    capture::FrameAnnotations notes;
    ASSERT_TRUE((*localizer)->Analyze(view, &notes).ok());
    const LivePose live = (*localizer)->Live();
    if (!live.valid) continue;
    ++fixes;
    const double error = std::hypot(live.pose.x - truth.x, live.pose.y - truth.y);
    worst_after_fix_m = std::max(worst_after_fix_m, error);
    // The record's pose at this frame's stamp: the live one.
    capture::PoseSample sample;
    ASSERT_TRUE((*localizer)->At(stamp, &sample));
    EXPECT_TRUE(notes.has_pose || sample.has_live_pose) << "frame " << k;
  }
  std::printf("localizer: %d of 41 frames with a pose, worst position error %.1f mm\n", fixes,
              1e3 * worst_after_fix_m);
  EXPECT_GE(fixes, 38) << "the first fix within the first three frames, then every frame";
  // The survey is 1 cm per axis with one tag misread by 15 cm: a few centimetres at worst.
  EXPECT_LT(worst_after_fix_m, 0.05);
  EXPECT_GE((*localizer)->Live().fixes, 30u);
}

// The `facing` scene from 0.8 m off its west tag with the mirror's nominal spec (7.7 px of model
// error, as the demo's calibration run has it): one tag found, its corners too vague for a fix,
// the far tag too small. The reason says so, tag by tag, from where the refused fit puts the cart.
TEST(LocalizerInProcess, NoFixIsDiagnosedTagByTag) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/facing.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto map = fiducial::FiducialMap::FromScene(*scene);
  ASSERT_TRUE(map.ok());
  const int size = 512;
  auto cam = Paraboloid(size);
  ASSERT_TRUE(cam.ok());
  auto renderer = sim::SceneRenderer::Create(*scene);
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
  const sim::CartGeometry geo;
  LocalizerOptions lo;
  lo.tracker.intrinsics_sigma_px = 0.015 * size;
  lo.filter.T_cart_camera = geom::SE3d::Translation(geo.camera_offset_m);
  OdometryHistory odometry;
  auto localizer = Localizer::Create(*scene, std::move(*map), **cam, lo, odometry);
  ASSERT_TRUE(localizer.ok()) << localizer.status().ToString();
  const geom::SE2d truth{0.8, 1.5, 0.0};
  odometry.Add({1'000'000'000, 0, 0, 0, 0});
  sim::RenderedFrame frame;
  ASSERT_TRUE((*renderer)->Render(**cam, sim::CameraPoseOf(geo, truth), {}, &frame).ok());
  image::Image gray(size, size, image::PixelFormat::kGray8);
  cv::Mat gray_mat = gray.AsMat();
  cv::cvtColor(frame.rgb.AsMat(), gray_mat, cv::COLOR_RGB2GRAY);
  capture::FrameAnnotations notes;
  ASSERT_TRUE((*localizer)->Analyze({gray.view(), 0, 1'000'000'000, {}}, &notes).ok());
  const LivePose live = (*localizer)->Live();
  std::printf("no fix: %s\n", live.no_fix_reason.c_str());
  ASSERT_FALSE(live.valid);
  EXPECT_NE(live.no_fix_reason.find("1 tag(s) found: id 0 ("), std::string::npos);
  EXPECT_NE(live.no_fix_reason.find("weak geometry"), std::string::npos);
  EXPECT_NE(live.no_fix_reason.find("the floor plan predicts id 0"), std::string::npos);
  EXPECT_NE(live.no_fix_reason.find("id 1 (9 px, not found: below the 14 px"), std::string::npos);
  EXPECT_NE(live.no_fix_reason.find("a fix needs"), std::string::npos);
}

}  // namespace
}  // namespace soi::cart::daemon
