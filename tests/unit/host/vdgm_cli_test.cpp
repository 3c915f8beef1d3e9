// `soi-sim object-capture` and `soi close-up` as processes: the object capture directory written
// and read back, every user camera rendered and scored against the simulator's truth, and a
// damaged capture.json refused by field.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "run_command.hpp"

namespace {

namespace fs = std::filesystem;

using soi::testing::Ran;
using soi::testing::RunCommand;

class VdgmCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("soi_vdgm_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(VdgmCli, CapturesAnObjectAndRendersScoredCloseUps) {
  const fs::path cap = dir_ / "urn";
  Ran c = RunCommand(std::string(SOI_SIM_PATH) + " object-capture " + SOI_SCENES_DIR +
                     "/gallery.yaml --object urn --out " + cap.string() +
                     " --size 160x120 --focal 140 --rings 2 --per-ring 6 --users 2");
  ASSERT_EQ(c.rc, 0) << c.out;
  EXPECT_NE(c.out.find("12 views and 2 user cameras"), std::string::npos) << c.out;
  for (const char* f : {"capture.json", "rough.obj", "views/view_011.png", "users/user_001.png",
                        "truth/user_001_ar.png", "truth/view_000_mask.png"})
    EXPECT_TRUE(fs::exists(cap / f)) << f;
  Ran r = RunCommand(std::string(SOI_CLI_PATH) + " close-up " + cap.string() + " --out " +
                     (dir_ / "out").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("simulator truth (an oracle"), std::string::npos) << r.out;
  std::ifstream in(dir_ / "out" / "frames.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["frames"].size(), 6u);  // three methods, two users
  for (const char* m : {"model", "vdtm", "vdgm"}) {
    const double psnr = j["summary"][m].value("mean_psnr_db", 0.0);
    EXPECT_GT(psnr, 10.0) << m;  // a wrong pose or camera convention lands near 5-8 dB
  }
  EXPECT_TRUE(fs::exists(dir_ / "out" / "vdgm" / "user_001.png"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "index.html"));
}

TEST_F(VdgmCli, RefusesAMissingOrDamagedCapture) {
  Ran r = RunCommand(std::string(SOI_CLI_PATH) + " close-up " + dir_.string() + " --out " +
                     (dir_ / "out").string());
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("no capture.json"), std::string::npos) << r.out;
  const fs::path cap = dir_ / "c";
  ASSERT_EQ(RunCommand(std::string(SOI_SIM_PATH) + " object-capture " + SOI_SCENES_DIR +
                       "/gallery.yaml --object urn --out " + cap.string() +
                       " --size 64x48 --focal 56 --rings 1 --per-ring 3 --users 1")
                .rc,
            0);
  std::ifstream in(cap / "capture.json");
  nlohmann::json j = nlohmann::json::parse(in);
  in.close();
  j["views"][1]["T_world_camera"]["q"] = {1, 0, 0};
  std::ofstream(cap / "capture.json") << j.dump();
  r = RunCommand(std::string(SOI_CLI_PATH) + " close-up " + cap.string() + " --out " +
                 (dir_ / "out").string());
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("views[1].T_world_camera: q has 4 numbers"), std::string::npos) << r.out;
  Ran bad = RunCommand(std::string(SOI_SIM_PATH) + " object-capture " + SOI_SCENES_DIR +
                       "/gallery.yaml --object vase --out " + (dir_ / "x").string());
  EXPECT_NE(bad.rc, 0);
  EXPECT_NE(bad.out.find("no object 'vase'"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("urn"), std::string::npos) << bad.out;  // the names it has
}

}  // namespace
