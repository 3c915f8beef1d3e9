// Intrinsic calibration on synthetic gallery views of a non-telecentric camera (issue figure:
// 0.25 px detection noise, non-telecentric RMS <= 0.35 px with parameters within 3 sigma of
// truth, the ideal model's RMS at least 5x higher).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "calibration_synthetic.hpp"
#include "soi/common/camera/camera_compare.hpp"
#include "soi/host/calibration/intrinsics.hpp"
#include "soi/host/calibration/report.hpp"

namespace soi::calib {
namespace {

// 40 gallery positions of the non-telecentric camera, starting from the nominal camera the
// operator has (an ideal paraboloid near the design values), the tags exactly surveyed.
testing::SyntheticOptions GalleryOptions(double sigma, std::uint64_t seed) {
  testing::SyntheticOptions o;
  o.scene_file = std::string(SOI_SCENES_DIR) + "/gallery.yaml";
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.start_camera = {
      "paraboloid", 1, 1024, 1024, {{"focal_radius", 480}, {"cx", 511.5}, {"cy", 511.5}}};
  o.frames = 40;
  o.line_spacing_m = 1.2;
  o.step_m = 0.6;
  o.pixel_sigma = sigma;
  o.prior_error_max_m = 0;
  o.prior_rotation_error_rad = 0;
  o.seed = seed;
  return o;
}

testing::SyntheticData GalleryViews(double sigma, std::uint64_t seed) {
  auto d = testing::MakeSynthetic(GalleryOptions(sigma, seed));
  EXPECT_TRUE(d.ok()) << d.status().ToString();
  return std::move(d).value();
}

TEST(CalibrationIntrinsics, NonTelecentricFitReachesTheIssueFigure) {
  const testing::SyntheticData d = GalleryViews(0.25, 7);
  ASSERT_GT(d.problem.observations.size(), 1000u);
  // The tags are exact here (a target known exactly): held there, so that a model's own error is
  // not absorbed by tags moving within their loose (5 cm) priors.
  IntrinsicsOptions io;
  io.free_fiducials = false;
  const IntrinsicsResult r = CalibrateIntrinsics(d.problem, io);
  std::printf("%s", r.ComparisonTable().c_str());
  const ModelFit* nt = r.Find("paraboloid_nontelecentric");
  const ModelFit* ideal = r.Find("paraboloid");
  const ModelFit* mei = r.Find("mei");
  ASSERT_NE(nt, nullptr);
  ASSERT_NE(ideal, nullptr);
  ASSERT_NE(mei, nullptr);
  EXPECT_TRUE(nt->converged) << nt->message;
  EXPECT_LE(nt->rms_px, 0.35);
  EXPECT_GE(ideal->rms_px, 5.0 * nt->rms_px);
  ASSERT_TRUE(nt->covariance_ok) << nt->covariance_message;
  const camera::CameraSpec truth = testing::TrueNonTelecentricCamera();
  int fitted = 0;
  for (const FittedParameter& p : nt->parameters) {
    if (!p.fitted) continue;
    ++fitted;
    const double t = truth.parameters.at(p.name);
    EXPECT_GT(p.sigma, 0) << p.name;
    EXPECT_LE(std::abs(p.value - t), 3 * p.sigma)
        << p.name << ": " << p.value << " vs truth " << t << " sigma " << p.sigma;
  }
  EXPECT_EQ(fitted, 9);
  // The fitted camera reprojects: the spec builds and its RMS matches the residuals.
  EXPECT_TRUE(camera::CreateCameraModel(nt->spec).ok());
  EXPECT_EQ(nt->residuals_px.size(), static_cast<size_t>(nt->observations_used));
  // The report carries every model.
  const nlohmann::json j = IntrinsicsToJson(r);
  EXPECT_EQ(j["fits"].size(), 3u);
  EXPECT_NE(IntrinsicsReportHtml(r).find("<svg"), std::string::npos);
}

TEST(CalibrationIntrinsics, NoiselessDataFitsToTheNoiseFloor) {
  const testing::SyntheticData d = GalleryViews(0.0, 3);
  IntrinsicsOptions o;
  o.models = {"paraboloid", "paraboloid_nontelecentric"};
  o.compute_covariance = false;
  const IntrinsicsResult r = CalibrateIntrinsics(d.problem, o);
  const ModelFit* nt = r.Find("paraboloid_nontelecentric");
  ASSERT_NE(nt, nullptr);
  EXPECT_LT(nt->rms_px, 1e-3);
  EXPECT_NEAR(nt->spec.parameters.at("k1"), 0.02, 1e-4);
  EXPECT_NEAR(nt->spec.parameters.at("tilt_y"), -0.02, 1e-4);
}

// A real survey: every tag off by up to 2 cm, one misread by 15 cm. With the tags free under the
// survey's robust prior the camera comes out as from an exact survey and the misread tag is
// named; held at the survey, the same data bend the camera model.
TEST(CalibrationIntrinsics, SurveyErrorsAndAMisreadTagCostTheCameraNothing) {
  testing::SyntheticOptions o = GalleryOptions(0.25, 11);
  o.prior_error_max_m = 0.02;
  o.prior_rotation_error_rad = 0.01;
  o.prior_sigma_position_m = 0.01;
  o.prior_sigma_rotation_rad = 0.02;
  Result<testing::SyntheticData> d = testing::MakeSynthetic(o);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  // The misread tag: the most observed one, 15 cm along its wall.
  const std::vector<int> per_tag = d->problem.ObservationsPerFiducial();
  const auto misread =
      static_cast<std::size_t>(std::max_element(per_tag.begin(), per_tag.end()) - per_tag.begin());
  FiducialPrior& f = d->problem.fiducials[misread];
  f.T_world_tag = SE3d(f.T_world_tag.rotation(),
                       f.T_world_tag.translation() + f.T_world_tag.rotation() * Vec3d(0.15, 0, 0));

  IntrinsicsOptions io;
  io.models = {"paraboloid", "paraboloid_nontelecentric"};
  io.compute_covariance = false;
  const IntrinsicsResult free_fit = CalibrateIntrinsics(d->problem, io);
  io.free_fiducials = false;
  const IntrinsicsResult fixed_fit = CalibrateIntrinsics(d->problem, io);
  const ModelFit* nt = free_fit.Find("paraboloid_nontelecentric");
  const ModelFit* nt_fixed = fixed_fit.Find("paraboloid_nontelecentric");
  ASSERT_NE(nt, nullptr);
  ASSERT_NE(nt_fixed, nullptr);
  EXPECT_TRUE(nt->converged) << nt->message;
  const Result<camera::CameraDifference> err = camera::CompareCameras(nt->spec, o.true_camera);
  const Result<camera::CameraDifference> err_fixed =
      camera::CompareCameras(nt_fixed->spec, o.true_camera);
  ASSERT_TRUE(err.ok() && err_fixed.ok());
  std::printf(
      "free tags: RMS %.3f px, %.3f px from the true camera; tags at the survey: RMS %.3f "
      "px, %.3f px from the true camera\n",
      nt->rms_px, err->rms_px, nt_fixed->rms_px, err_fixed->rms_px);
  EXPECT_LE(nt->rms_px, 0.35);
  EXPECT_LT(err->rms_px, 0.5);
  EXPECT_GT(err_fixed->rms_px, 2 * err->rms_px);
  ASSERT_EQ(nt->prior_outliers.size(), 1u);
  EXPECT_EQ(nt->prior_outliers[0].id, f.id);
  EXPECT_NEAR(nt->prior_outliers[0].moved_m, 0.15, 0.03);
  EXPECT_TRUE(nt_fixed->prior_outliers.empty());
}

TEST(CalibrationIntrinsics, OptionsAreValidatedUpFront) {
  const testing::SyntheticData d = GalleryViews(0.25, 1);
  IntrinsicsOptions o;
  std::string why;
  o.models = {"fisheye"};
  why = o.Validate().message();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("fisheye"), std::string::npos);
  EXPECT_THROW(CalibrateIntrinsics(d.problem, o), std::invalid_argument);
  o = {};
  o.nominal_pinhole_distance = 0.001;
  why = o.Validate().message();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("nominal_pinhole_distance"), std::string::npos);
  EXPECT_THROW(CalibrateIntrinsics(CalibrationProblem{}, IntrinsicsOptions{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace soi::calib
