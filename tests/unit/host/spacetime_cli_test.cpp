// `soi-sim multi-video` and `soi spacetime` as processes: a small dynamic capture filmed and
// read back, its offsets, colours and novel-view probes scored against the simulator's truth,
// the trajectory rendered to a video; a directory without rig.json and a static scene refused
// with messages that say why.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "run_command.hpp"
#include "soi/common/media/video_file.hpp"

namespace {

namespace fs = std::filesystem;

using soi::testing::Ran;
using soi::testing::RunCommand;

std::string Sim() {
  return std::string(SOI_SIM_PATH) + " multi-video ";
}
std::string Soi() {
  return std::string(SOI_CLI_PATH) + " spacetime ";
}

class SpacetimeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("soi_spacetime_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(SpacetimeCli, FilmsAndRendersAScoredCapture) {
  const fs::path cap = dir_ / "cap", out = dir_ / "out";
  // --max-start-offset: the default (0.4 s) must be under half of a 0.6 s video.
  const Ran c =
      RunCommand(Sim() + "stage --scenes-dir " + SOI_SCENES_DIR + " --out " + cap.string() +
                 " --cameras 3 --duration 0.6 --max-start-offset 0.25 --size 160x96 "
                 "--probes 2");
  ASSERT_EQ(c.rc, 0) << c.out;
  EXPECT_NE(c.out.find("arc of 3 cameras, 15 frames each"), std::string::npos) << c.out;
  for (const char* f : {"rig.json", "videos/cam_00.mkv", "videos/cam_02.mkv", "truth/truth.json",
                        "truth/probe_001.png"})
    EXPECT_TRUE(fs::exists(cap / f)) << f;
  EXPECT_FALSE(fs::exists(cap / "videos/cam_00.wav"));  // the audio is inside the video

  const Ran r = RunCommand(Soi() + cap.string() + " --out " + out.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("time offsets from the clap"), std::string::npos) << r.out;
  for (const char* f : {"report.txt", "spacetime.json", "spacetime.mp4", "index.html",
                        "trajectory.json", "probes/probe_001.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  std::ifstream in(out / "spacetime.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_TRUE(j.contains("score")) << j.dump(2);
  const nlohmann::json& s = j["score"];
  EXPECT_LT(s.value("offset_rms_s", 1.0), 0.001);  // a frame is 40 ms; the clap gives < 1 ms
  ASSERT_TRUE(s.contains("mean_db")) << s.dump(2);
  for (const char* m : {"spacetime", "nearest", "cross_fade"}) {
    const double db = s["mean_db"].value(m, 0.0);
    EXPECT_GT(db, 12.0) << m;  // a wrong time or camera lands far lower
    EXPECT_LT(db, 80.0) << m;
  }
  ASSERT_EQ(j["cameras"].size(), 3u);
  EXPECT_EQ(j["cameras"][0].value("offset_s", 1.0), 0.0);
  // The trajectory's video holds every rendered frame.
  soi::Result<soi::media::VideoInfo> v = soi::media::ProbeVideo(out / "spacetime.mp4");
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->frames, j["trajectory"].value("frames", -1));
  EXPECT_GT(v->frames, 10);
  std::ifstream rep(out / "report.txt");
  std::stringstream report;
  report << rep.rdbuf();
  EXPECT_NE(report.str().find("scored against the simulator's truth"), std::string::npos);

  // Spatial alignment: the cameras panned onto a point of the reference image.
  const Ran al = RunCommand(Soi() + cap.string() + " --out " + (dir_ / "aligned").string() +
                            " --align 80,40 --no-video");
  ASSERT_EQ(al.rc, 0) << al.out;
  std::ifstream ain(dir_ / "aligned" / "spacetime.json");
  const nlohmann::json aj = nlohmann::json::parse(ain);
  EXPECT_EQ(aj["cameras"][0]["pan_px"], nlohmann::json::array({0.0, 0.0}));
  double moved = 0;
  for (const auto& cam : aj["cameras"])
    moved += std::abs(cam["pan_px"][0].get<double>()) + std::abs(cam["pan_px"][1].get<double>());
  EXPECT_GT(moved, 0.1);  // misaligned, unsynchronised cameras do not coincide by themselves
  EXPECT_NE(RunCommand(Soi() + cap.string() + " --out " + (dir_ / "x").string() +
                       " --align 9999,40 --no-video")
                .out.find("outside"),
            std::string::npos);

  // The interactive viewer, scripted, under a virtual X server.
  if (RunCommand("command -v xvfb-run").rc != 0) GTEST_SKIP() << "xvfb-run not installed";
  {
    std::ofstream script(dir_ / "view.script");
    script << "1 drag 40 0\n2 wheel 3\n";
  }
  const fs::path shot = dir_ / "view.png";
  const Ran viewed =
      RunCommand("xvfb-run -a -s '-screen 0 640x480x24' " + Soi() + cap.string() + " --out " +
                 (dir_ / "view").string() + " --view --frames 4 --script " +
                 (dir_ / "view.script").string() + " --screenshot " + shot.string());
  if (viewed.rc == 7) GTEST_SKIP() << "no X server or OpenGL under xvfb-run (exit 7)";
  ASSERT_EQ(viewed.rc, 0) << viewed.out;
  EXPECT_NE(viewed.out.find("viewed 4 frames"), std::string::npos) << viewed.out;
  EXPECT_TRUE(fs::exists(shot));
}

TEST_F(SpacetimeCli, RefusesADirectoryWithoutRigJson) {
  const Ran r = RunCommand(Soi() + dir_.string() + " --out " + (dir_ / "out").string());
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("rig.json"), std::string::npos) << r.out;
}

TEST_F(SpacetimeCli, RefusesAStaticScene) {
  const Ran r = RunCommand(Sim() + "office --scenes-dir " + SOI_SCENES_DIR + " --out " +
                           (dir_ / "cap").string() +
                           " --cameras 2 --duration 0.6 --max-start-offset 0.1 --size 64x48");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("static"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "cap" / "rig.json"));
}

}  // namespace
