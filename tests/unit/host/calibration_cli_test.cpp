// `soi calibrate intrinsics` and `soi bundle` as processes on a synthetic capture dataset:
// results and reports written, exit codes, errors that name what is wrong.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "calibration_synthetic.hpp"

namespace soi::calib {
namespace {

namespace fs = std::filesystem;

int RunSoi(const std::string& args, std::string* output) {
  const fs::path log = fs::temp_directory_path() / ("soi_calib_cli_" + std::to_string(::getpid()));
  const std::string cmd = std::string(SOI_CLI_PATH) + " " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(log);
  output->assign(std::istreambuf_iterator<char>(in), {});
  fs::remove(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// The true poses as a soi-sim truth log (the synthetic frames are 0.1 s apart; the camera turns
// about z only).
void WriteTruthLog(const fs::path& p, const std::vector<SE3d>& poses) {
  std::ofstream f(p);
  f << "t_s,cam_tx,cam_ty,cam_qw,cam_qz\n";
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto& q = poses[i].rotation();
    const auto& t = poses[i].translation();
    f << Num(0.1 * static_cast<double>(i)) << ',' << Num(t.x()) << ',' << Num(t.y()) << ','
      << Num(q.w()) << ',' << Num(q.z()) << '\n';
  }
}

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

class CalibrationCli : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("soi_calib_cli_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    testing::SyntheticOptions o;
    o.scene_file = std::string(SOI_SCENES_DIR) + "/gallery.yaml";
    o.true_camera = testing::TrueNonTelecentricCamera();
    o.start_camera = {
        "paraboloid", 1, 1024, 1024, {{"focal_radius", 480}, {"cx", 511.5}, {"cy", 511.5}}};
    o.frames = 40;
    o.line_spacing_m = 1.2;
    o.step_m = 0.6;
    o.pixel_sigma = 0.25;
    o.prior_error_max_m = 0;
    o.prior_rotation_error_rad = 0;
    o.seed = 7;
    auto d = testing::MakeSynthetic(o);
    ASSERT_TRUE(d.ok());
    ASSERT_TRUE(testing::WriteSyntheticDataset(root_ / "run", d->problem).ok());
    run_truth_ = d->true_poses;
  }
  // Kept when a test fails, to look at what the commands wrote.
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(root_);
  }
  fs::path root_;
  std::vector<SE3d> run_truth_;
};

TEST_F(CalibrationCli, CalibratesThenBundleAdjusts) {
  std::string out;
  ASSERT_EQ(RunSoi("calibrate intrinsics " + (root_ / "run").string() + " --out " +
                       (root_ / "cal").string() + " --sigma-px 0.25",
                   &out),
            0)
      << out;
  EXPECT_NE(out.find("paraboloid_nontelecentric"), std::string::npos) << out;
  const nlohmann::json intr = ReadJson(root_ / "cal" / "intrinsics.json");
  ASSERT_EQ(intr["fits"].size(), 3u);
  EXPECT_LE(intr["fits"][1]["rms_px"].get<double>(), 0.35);
  EXPECT_TRUE(fs::exists(root_ / "cal" / "intrinsics.html"));

  ASSERT_EQ(RunSoi("bundle " + (root_ / "run").string() + " --out " + (root_ / "ba").string() +
                       " --intrinsics " + (root_ / "cal" / "intrinsics.json").string() +
                       " --sigma-px 0.25 --covariance-frames 5",
                   &out),
            0)
      << out;
  const nlohmann::json ba = ReadJson(root_ / "ba" / "bundle.json");
  EXPECT_TRUE(ba["summary"]["usable"].get<bool>());
  EXPECT_LT(ba["summary"]["rms_px"].get<double>(), 0.35);
  EXPECT_EQ(ba["frames"].size(), 40u);
  EXPECT_EQ(ba["pose_covariances"].size(), 5u);
  std::ifstream html(root_ / "ba" / "bundle.html");
  const std::string text((std::istreambuf_iterator<char>(html)), {});
  EXPECT_NE(text.find("<svg"), std::string::npos);
}

// Two runs of one camera: one intrinsic fit over both, then bundle and error model per run and a
// table of them.
TEST_F(CalibrationCli, BatchCalibratesSeveralRunsWithOneCamera) {
  testing::SyntheticOptions o;
  o.scene_file = std::string(SOI_SCENES_DIR) + "/office.yaml";
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.frames = 30;
  o.line_spacing_m = 0.8;
  o.step_m = 0.4;
  o.pixel_sigma = 0.25;
  o.start_camera = {
      "paraboloid", 1, 1024, 1024, {{"focal_radius", 480}, {"cx", 511.5}, {"cy", 511.5}}};
  // Tape-measured exactly, as the first run: with the default 10 cm tape errors on so short a run
  // the fit over both runs leaves 1.4 px RMS and the bundle's fiducials 2.6 cm (median) from the
  // truth, more than the error model's 1 cm fiducial bound (then 67 % and 50 % of the frames
  // hold).
  o.prior_error_max_m = 0;
  o.prior_rotation_error_rad = 0;
  o.seed = 11;
  auto d = testing::MakeSynthetic(o);
  ASSERT_TRUE(d.ok());
  ASSERT_TRUE(testing::WriteSyntheticDataset(root_ / "office" / "dataset", d->problem).ok());
  WriteTruthLog(root_ / "run_truth.csv", run_truth_);
  WriteTruthLog(root_ / "office_truth.csv", d->true_poses);
  std::string out;
  ASSERT_EQ(
      RunSoi("calibrate batch " + (root_ / "run").string() + " " +
                 (root_ / "office" / "dataset").string() + " --out " + (root_ / "batch").string() +
                 " --sigma-px 0.25 --truth " + (root_ / "run_truth.csv").string() + " " +
                 (root_ / "office_truth.csv").string(),
             &out),
      0)
      << out;
  const nlohmann::json b = ReadJson(root_ / "batch" / "batch.json");
  ASSERT_EQ(b["runs"].size(), 2u);
  EXPECT_EQ(b["runs"][0]["run"], "run");
  EXPECT_EQ(b["runs"][1]["run"], "office");  // `.../office/dataset` is named by its run
  for (const auto& r : b["runs"]) {
    EXPECT_LT(r["bundle_rms_px"].get<double>(), 0.5) << r.dump();
  }
  // The error model bounds each run's bundle-adjusted poses, with its adjusted fiducials and
  // the fitted camera (the records' live poses are 5 cm off and their camera's focal is wrong,
  // so few frames were bounded from them): every frame is bounded and the bound holds against
  // the truth. Its tightness is printed, not checked: the bundle's poses are 1 to 2 mm off while
  // 1 px and 1 cm are worst-case bounds (median bound / true error 8.4 and 22 here).
  for (const char* run : {"run", "office"}) {
    const nlohmann::json e = ReadJson(root_ / "batch" / run / "error_model.json");
    const nlohmann::json& s = e["summary"];
    EXPECT_NE(s["poses"].get<std::string>().find("bundle.json"), std::string::npos) << run;
    EXPECT_NE(s["camera"].get<std::string>().find("intrinsics.json"), std::string::npos) << run;
    EXPECT_EQ(s["bounded"].get<double>(), s["frames"].get<double>()) << run << s.dump();
    EXPECT_GE(s["true_error_within_bound"].get<double>(), 0.999) << run << s.dump();
    EXPECT_LT(s["bound_median_m"].get<double>(), 0.025) << run << s.dump();
    std::printf(
        "%s: bound median %.1f mm, true error within the bound %.1f %%, median bound / "
        "true error %.2f\n",
        run, s["bound_median_m"].get<double>() * 1e3,
        s["true_error_within_bound"].get<double>() * 100,
        s["bound_over_true_error_median"].get<double>());
  }
  {
    std::ifstream html(root_ / "batch" / "office" / "error_model.html");
    const std::string text((std::istreambuf_iterator<char>(html)), {});
    EXPECT_NE(text.find("Error-bound map over the floor"), std::string::npos);
    EXPECT_NE(text.find("<svg"), std::string::npos);
  }
  const nlohmann::json intr = ReadJson(root_ / "batch" / "intrinsics" / "intrinsics.json");
  const nlohmann::json one = ReadJson(root_ / "batch" / "run" / "bundle.json");
  const nlohmann::json two = ReadJson(root_ / "batch" / "office" / "bundle.json");
  // One camera from both runs' corners.
  EXPECT_EQ(intr["fits"][1]["observations_used"].get<int>(),
            one["summary"]["observations"].get<int>() + two["summary"]["observations"].get<int>())
      << intr["fits"][1].dump().substr(0, 400);
  EXPECT_TRUE(fs::exists(root_ / "batch" / "batch.html"));
  EXPECT_NE(out.find("office"), std::string::npos) << out;
}

// `soi eval poses` tells the run's placement in the world from its shape: against a truth log
// moved by a rigid planar motion the absolute error grows by the motion, the error after the
// best rigid alignment stays what it was against the true log.
TEST_F(CalibrationCli, EvalPosesSeparatesPlacementFromShape) {
  std::string out;
  WriteTruthLog(root_ / "truth.csv", run_truth_);
  ASSERT_EQ(RunSoi("eval poses " + (root_ / "run").string() + " --truth " +
                       (root_ / "truth.csv").string() + " --json",
                   &out),
            0)
      << out;
  const nlohmann::json at_truth = nlohmann::json::parse(out);
  const SE3d G = geom::LiftToSE3(SE2d{0.3, -0.2, 2.0 * M_PI / 180.0}, 0.0);
  std::vector<SE3d> moved;
  for (const SE3d& T : run_truth_) moved.push_back(G * T);
  WriteTruthLog(root_ / "moved.csv", moved);
  ASSERT_EQ(RunSoi("eval poses " + (root_ / "run").string() + " --truth " +
                       (root_ / "moved.csv").string() + " --json",
                   &out),
            0)
      << out;
  const nlohmann::json at_moved = nlohmann::json::parse(out);
  const double abs_true = at_truth["position_rms_m"].get<double>();
  const double abs_moved = at_moved["position_rms_m"].get<double>();
  const double aligned_moved = at_moved["aligned_position_rms_m"].get<double>();
  std::printf(
      "live poses: %.1f mm against the truth, %.1f mm against the moved truth, %.1f mm "
      "after alignment (rotation %.3f deg)\n",
      abs_true * 1e3, abs_moved * 1e3, aligned_moved * 1e3,
      at_moved["aligned_rotation_deg"].get<double>());
  EXPECT_GT(abs_moved, 0.25);
  EXPECT_LE(aligned_moved, abs_true + 1e-9);  // the best alignment does no worse than none
  EXPECT_NEAR(aligned_moved, at_truth["aligned_position_rms_m"].get<double>(), 1e-3);
  EXPECT_NEAR(at_moved["aligned_rotation_deg"].get<double>(),
              at_truth["aligned_rotation_deg"].get<double>() + 2.0, 0.01);
  EXPECT_NEAR(at_moved["similarity_scale"].get<double>(), 1.0, 0.05);
  EXPECT_LE(at_moved["similarity_position_rms_m"].get<double>(), aligned_moved + 1e-9);
}

TEST_F(CalibrationCli, BadInputGetsAClearErrorAndExitCode) {
  std::string out;
  EXPECT_EQ(
      RunSoi("bundle " + (root_ / "missing").string() + " --out " + (root_ / "ba").string(), &out),
      3);
  EXPECT_NE(out.find("missing"), std::string::npos) << out;
  EXPECT_EQ(RunSoi("bundle " + (root_ / "run").string() + " --out " + (root_ / "ba").string() +
                       " --solver cholesky",
                   &out),
            2);
  EXPECT_NE(out.find("--solver"), std::string::npos) << out;
  EXPECT_EQ(RunSoi("bundle " + (root_ / "run").string() + " --out " + (root_ / "ba").string() +
                       " --planar-weight -2",
                   &out),
            2);
  EXPECT_NE(out.find("planar_weight"), std::string::npos) << out;
  {
    std::ofstream bad(root_ / "bad.json");
    bad << "{\"fits\": 3}";
  }
  EXPECT_EQ(RunSoi("bundle " + (root_ / "run").string() + " --out " + (root_ / "ba").string() +
                       " --intrinsics " + (root_ / "bad.json").string(),
                   &out),
            3);
  EXPECT_NE(out.find("fits"), std::string::npos) << out;
  // The error model's bundle and camera inputs name the file and the field.
  EXPECT_EQ(RunSoi("error-model " + (root_ / "run").string() + " --out " + (root_ / "em").string() +
                       " --intrinsics " + (root_ / "bad.json").string(),
                   &out),
            3);
  EXPECT_NE(out.find("bad.json: field \"fits\""), std::string::npos) << out;
  EXPECT_EQ(RunSoi("error-model " + (root_ / "run").string() + " --out " + (root_ / "em").string() +
                       " --poses " + (root_ / "bad.json").string(),
                   &out),
            3);
  EXPECT_NE(out.find("bad.json: fiducials"), std::string::npos) << out;
  EXPECT_EQ(RunSoi("calibrate intrinsics " + (root_ / "run").string() + " --out " +
                       (root_ / "cal").string() + " --models fisheye",
                   &out),
            2);
  EXPECT_NE(out.find("fisheye"), std::string::npos) << out;
}

}  // namespace
}  // namespace soi::calib
