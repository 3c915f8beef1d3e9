// `soi calibrate intrinsics` and `soi bundle` as processes on a synthetic capture dataset:
// results and reports written, exit codes, errors that name what is wrong.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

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
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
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
  EXPECT_EQ(RunSoi("calibrate intrinsics " + (root_ / "run").string() + " --out " +
                       (root_ / "cal").string() + " --models fisheye",
                   &out),
            2);
  EXPECT_NE(out.find("fisheye"), std::string::npos) << out;
}

}  // namespace
}  // namespace soi::calib
