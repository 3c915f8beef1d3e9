// The error-model controller (`soi error-model`'s work) on a synthetic capture dataset: options
// rejected by name, every frame bounded, the true error within the bound, the files written.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "calibration_synthetic.hpp"
#include "options_test_util.hpp"
#include "soi/host/calibration/bundle.hpp"
#include "soi/host/calibration/report.hpp"
#include "soi/host/errormodel/controller.hpp"
#include "temp_path.hpp"

namespace soi::errormodel {
namespace {

namespace fs = std::filesystem;

// The synthetic truth at a stamp: one pose every 0.1 s (as the synthetic dataset's stamps).
std::function<Vec2d(double)> TruePosition(const std::vector<calib::SE3d>& truth) {
  return [&truth](double t_s) {
    const auto k = std::min(truth.size() - 1, static_cast<std::size_t>(std::lround(t_s / 0.1)));
    return Vec2d(truth[k].translation().head<2>());
  };
}

// A synthetic gallery walk of the non-telecentric camera: rows 1.2 m apart, a frame every `step_m`.
calib::testing::SyntheticOptions GalleryWalk(int frames, double step_m) {
  calib::testing::SyntheticOptions so;
  so.scene_file = std::string(SOI_SCENES_DIR) + "/gallery.yaml";
  so.true_camera = calib::testing::TrueNonTelecentricCamera();
  so.frames = frames;
  so.line_spacing_m = 1.2;
  so.step_m = step_m;
  return so;
}

ErrorModelRunOptions Valid() {
  ErrorModelRunOptions o;
  o.dataset = "run";
  o.out = "out";
  return o;
}

TEST(ErrorModelRun, OptionsAreValidatedByName) {
  EXPECT_TRUE(Valid().Validate().ok());
  ErrorModelRunOptions o = Valid();
  o.dataset.clear();
  soi::testing::ExpectRejected(o, "dataset");
  o = Valid();
  o.out.clear();
  soi::testing::ExpectRejected(o, "out");
  o = Valid();
  o.pixel_bound_px = -1;
  soi::testing::ExpectRejected(o, "pixel_bound_px");
  o = Valid();
  o.fiducial_bound_m = 11;
  soi::testing::ExpectRejected(o, "fiducial_bound_m");
  o = Valid();
  o.step = 0;
  soi::testing::ExpectRejected(o, "step");
  o = Valid();
  o.threads = 0;
  soi::testing::ExpectRejected(o, "threads");
  o = Valid();
  o.method = BoundMethod::kCovariance;  // needs a bundle's covariances
  soi::testing::ExpectRejected(o, "poses");
  o = Valid();
  o.covariance_coverage = 1;
  soi::testing::ExpectRejected(o, "covariance_coverage");
  EXPECT_FALSE(ParseBoundMethod("hull").ok());
  EXPECT_EQ(*ParseBoundMethod("covariance"), BoundMethod::kCovariance);
  // The run refuses them before it opens anything.
  o = Valid();
  o.step = 0;
  EXPECT_EQ(RunErrorModel(o).status().code(), StatusCode::kInvalidArgument);
}

TEST(ErrorModelRun, BoundsEveryFrameOfASyntheticRunAndWritesItsFiles) {
  calib::testing::SyntheticOptions so = GalleryWalk(12, 0.6);
  so.pixel_sigma = 0.25;
  so.prior_error_max_m = 0;
  so.prior_rotation_error_rad = 0;
  so.live_pose_sigma_m = 0.01;
  so.seed = 3;
  auto d = calib::testing::MakeSynthetic(so);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const fs::path root = sim::hil::TempPath("soi_errormodel_run");
  ASSERT_TRUE(calib::testing::WriteSyntheticDataset(root / "run", d->problem).ok());

  ErrorModelRunOptions o;
  o.dataset = (root / "run").string();
  o.out = (root / "out").string();
  o.progress.write = [](std::string_view) {};
  // The truth: the synthetic poses, one every 0.1 s (as the dataset's stamps).
  const std::vector<calib::SE3d> truth = d->true_poses;
  o.true_position = TruePosition(truth);
  std::string logged;
  o.log = [&logged](std::string_view line) { logged += line; };
  auto s = RunErrorModel(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->frames, d->problem.frames.size());
  EXPECT_GT(s->bounded, 0u);
  EXPECT_LE(s->bound_min_m, s->bound_median_m);
  EXPECT_LE(s->bound_median_m, s->bound_max_m);
  EXPECT_GT(s->diagonal_m, 1.0);
  EXPECT_EQ(s->pixel_bound_source, "default");
  EXPECT_NE(logged.find("detection bound 1.000 px"), std::string::npos) << logged;
  EXPECT_GT(s->with_truth, 0u);
  EXPECT_GE(s->true_error_within_bound, 0.0);
  EXPECT_LE(s->true_error_within_bound, 1.0);
  std::ifstream in(s->json_path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["format"], "soi-error-model");
  EXPECT_EQ(j["frames"].size(), s->frames);
  EXPECT_EQ(j["summary"]["bounded"].get<std::size_t>(), s->bounded);
  std::ifstream html(s->html_path);
  const std::string page((std::istreambuf_iterator<char>(html)), {});
  EXPECT_NE(page.find("Error-bound map over the floor"), std::string::npos);
  EXPECT_NE(page.find("<svg"), std::string::npos);
  EXPECT_TRUE(fs::exists(s->svg_path));
  fs::remove_all(root);
}

// The bound propagated by the bundle: its pose covariances at 99.9 % of a 2-D Gaussian. Every
// frame with a covariance is bounded, by k sigma of its horizontal block, and the truth falls
// within nearly every bound (tags surveyed to 1 cm, the bundle's sigmas honest).
TEST(ErrorModelRun, TheBundlesCovarianceBoundsEveryFrame) {
  calib::testing::SyntheticOptions so = GalleryWalk(40, 0.3);
  so.pixel_sigma = 0.5;
  so.prior_error_max_m = 0.01;
  so.prior_sigma_position_m = 0.01;
  so.live_pose_sigma_m = 0.02;
  so.seed = 5;
  auto d = calib::testing::MakeSynthetic(so);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  d->problem.camera = so.true_camera;  // a calibrated camera
  const fs::path root = sim::hil::TempPath("soi_errormodel_cov");
  ASSERT_TRUE(calib::testing::WriteSyntheticDataset(root / "run", d->problem).ok());
  calib::BundleOptions bo;
  bo.covariance_frames = -1;
  const calib::BundleResult b = calib::BundleAdjust(d->problem, bo);
  ASSERT_TRUE(b.summary.covariance_ok) << b.summary.covariance_message;
  {
    std::ofstream f(root / "bundle.json");
    f << calib::BundleToJson(d->problem, b).dump();
  }
  ErrorModelRunOptions o;
  o.dataset = (root / "run").string();
  o.out = (root / "out").string();
  o.poses = (root / "bundle.json").string();
  o.method = BoundMethod::kCovariance;
  o.progress.write = [](std::string_view) {};
  const std::vector<calib::SE3d> truth = d->true_poses;
  o.true_position = TruePosition(truth);
  auto s = RunErrorModel(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->method, "covariance");
  EXPECT_EQ(s->bounded, b.summary.covariances.size());
  EXPECT_GT(s->bound_min_m, 0.0);
  ASSERT_GT(s->with_truth, 30u);
  std::printf(
      "covariance bound: %zu frames, median %.2f mm, true error within %.1f %%, median "
      "bound / true %.2f\n",
      s->bounded, s->bound_median_m * 1e3, 100 * s->true_error_within_bound,
      s->bound_over_true_error_median);
  EXPECT_GE(s->true_error_within_bound, 0.95);
  EXPECT_LT(s->bound_over_true_error_median, 10.0);
  // A bundle.json without covariances is named.
  {
    std::ofstream f(root / "nocov.json");
    nlohmann::json j = calib::BundleToJson(d->problem, b);
    j["pose_covariances"] = nlohmann::json::array();
    f << j.dump();
  }
  o.poses = (root / "nocov.json").string();
  const Status none = RunErrorModel(o).status();
  EXPECT_NE(none.message().find("--covariance-frames -1"), std::string::npos) << none.ToString();
  fs::remove_all(root);
}

}  // namespace
}  // namespace soi::errormodel
