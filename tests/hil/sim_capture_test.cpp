// soi-sim-capture as a process: by default its live pose is the cart's own fix against a
// surveyed map (never the truth), labelled in the metadata; `--live-pose truth` is the named
// oracle. Scored against the truth log it writes.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "soi/common/dataset/reader.hpp"
#include "temp_path.hpp"

namespace {

namespace fs = std::filesystem;
using namespace soi;  // NOLINT(google-build-using-namespace)

int Capture(const fs::path& out, const std::string& extra) {
  const std::string cmd = std::string(SOI_SIM_CAPTURE) +
                          " --scene gallery --spacing 0.3 --size 384 --limit 40 --threads 2 "
                          "--region 0.4 0.4 3.4 2.2 --out " +
                          out.string() + " " + extra + " > " + (out.string() + ".log") + " 2>&1";
  return std::system(cmd.c_str());
}

TEST(SimCapture, LivePoseIsTheCartsOwnFixNotTheTruth) {
  const fs::path root = sim::hil::TempPath("soi_sim_capture");
  fs::create_directories(root);
  ASSERT_EQ(Capture(root / "tracker", ""), 0) << "see " << (root / "tracker.log");
  ASSERT_EQ(Capture(root / "truth", "--live-pose truth"), 0) << "see " << (root / "truth.log");
  auto tracked = dataset::DatasetReader::Open(root / "tracker" / "dataset");
  auto oracle = dataset::DatasetReader::Open(root / "truth" / "dataset");
  ASSERT_TRUE(tracked.ok()) << tracked.status().ToString();
  ASSERT_TRUE(oracle.ok()) << oracle.status().ToString();
  EXPECT_EQ((*tracked)->metadata().config.value("live_pose", ""), "tracker: fix per frame");
  EXPECT_EQ((*oracle)->metadata().config.value("live_pose", ""), "truth (oracle)");
  // The surveyed map, with its sigmas, is the metadata's fiducials.
  ASSERT_TRUE((*tracked)->metadata().fiducials.is_array());
  EXPECT_TRUE((*tracked)->metadata().fiducials[0].contains("sigma_position_m"));
  ASSERT_EQ((*tracked)->frame_count(), (*oracle)->frame_count());
  int with_pose = 0, differs = 0;
  double worst = 0;
  for (std::size_t k = 0; k < (*tracked)->frame_count(); ++k) {
    const dataset::FrameRecord& a = (*tracked)->record(k);
    const dataset::FrameRecord& b = (*oracle)->record(k);  // the truth
    if (a.flags & dataset::kFlagPoseInvalid) continue;
    ++with_pose;
    EXPECT_FALSE(a.detections.empty()) << "frame " << k << ": a fix without detections";
    const double e = std::hypot(a.position[0] - b.position[0], a.position[1] - b.position[1]);
    worst = std::max(worst, e);
    differs += e > 1e-6 ? 1 : 0;
  }
  RecordProperty("frames_with_a_fix", with_pose);
  EXPECT_GE(with_pose, 20);
  EXPECT_EQ(differs, with_pose) << "a live pose equal to the truth";
  EXPECT_LT(worst, 0.5) << "a fix half a metre off";
  fs::remove_all(root);
}

#ifdef SOI_CLI
// `soi compress` on that capture: only the frames the cart placed go into the sea (a frame flagged
// without a fix has no pose to stand at), and --width stores them resampled with their camera.
TEST(SimCapture, CompressTakesFramesWithAFixAtTheWidthAsked) {
  const fs::path root = sim::hil::TempPath("soi_sim_capture_compress");
  fs::create_directories(root);
  ASSERT_EQ(Capture(root / "run", ""), 0) << "see " << (root / "run.log");
  auto reader = dataset::DatasetReader::Open(root / "run" / "dataset");
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  std::size_t placed = 0;
  for (std::size_t k = 0; k < (*reader)->frame_count(); ++k)
    placed += ((*reader)->record(k).flags & dataset::kFlagPoseInvalid) == 0 ? 1 : 0;
  const std::size_t unplaced = (*reader)->frame_count() - placed;
  auto compress = [&](const std::string& args) {
    const std::string cmd = std::string(SOI_CLI) + " compress " + (root / "run").string() + " " +
                            args + " > " + (root / "compress.log").string() + " 2>&1";
    return std::system(cmd.c_str());
  };
  ASSERT_EQ(compress("--width 192 -o " + (root / "sea.soi").string() + " --json " +
                     (root / "sea.json").string()),
            0)
      << "see " << (root / "compress.log");
  std::ifstream in(root / "sea.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("images").get<std::size_t>(), placed);
  EXPECT_EQ(j.at("frames_without_pose").get<std::size_t>(), unplaced);
  EXPECT_EQ(j.at("width").get<int>(), 192);
  EXPECT_EQ(j.at("height").get<int>(), 192);
  EXPECT_GT(j.at("mean_psnr").get<double>(), 30.0);
  // A width the frames cannot be resampled to in whole pixels is refused, naming the option.
  EXPECT_NE(compress("--width 500 -o " + (root / "bad.soi").string()), 0);
  std::ifstream log(root / "compress.log");
  std::stringstream text_stream;
  text_stream << log.rdbuf();
  const std::string text = text_stream.str();
  EXPECT_NE(text.find("--width 500"), std::string::npos) << text;
  fs::remove_all(root);
}
#endif  // SOI_CLI

}  // namespace
