// The render controller (`soi render`'s work): options rejected by name, and a small run over a
// rendered gallery container through the prefetcher's cut, scored against a true-image function
// the test passes in (the controller links no simulator), with its files written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <vector>

#include "options_test_util.hpp"
#include "sea_test_capture.hpp"
#include "soi/host/novel_view/controller.hpp"
#include "soi/host/sea/sea.hpp"

namespace soi::novel_view {
namespace {

namespace fs = std::filesystem;

RenderRunOptions Valid() {
  RenderRunOptions o;
  o.input = "sea.soi";
  o.path = "gallery";
  o.out = "out";
  return o;
}

TEST(RenderRun, OptionsAreValidatedByName) {
  EXPECT_TRUE(Valid().Validate().ok());
  RenderRunOptions o = Valid();
  o.input.clear();
  soi::testing::ExpectRejected(o, "input");
  o = Valid();
  o.path.clear();
  soi::testing::ExpectRejected(o, "path");
  o = Valid();
  o.out.clear();
  soi::testing::ExpectRejected(o, "out");
  o = Valid();
  o.method = "nearestest";
  soi::testing::ExpectRejected(o, "method");
  o = Valid();
  o.view = "fisheye";
  soi::testing::ExpectRejected(o, "view");
  o = Valid();
  o.size = "512";
  soi::testing::ExpectRejected(o, "size");
  o = Valid();
  o.step_m = 0;
  soi::testing::ExpectRejected(o, "step_m");
  o = Valid();
  o.threads = 0;
  soi::testing::ExpectRejected(o, "threads");
  o = Valid();
  o.budget_mb = -1;
  soi::testing::ExpectRejected(o, "budget_mb");
  o = Valid();
  o.reader_mb_s = 0;
  soi::testing::ExpectRejected(o, "reader_mb_s");
  o = Valid();
  o.speed_m_s = 0;
  soi::testing::ExpectRejected(o, "speed_m_s");
  o = Valid();
  o.poses = "bundle.json";
  o.true_pose = [](double) { return TruePose{}; };
  soi::testing::ExpectRejected(o, "poses");
  // The run refuses them before it opens anything.
  o = Valid();
  o.view = "fisheye";
  EXPECT_EQ(RunRender(o).status().code(), StatusCode::kInvalidArgument);
}

TEST(RenderRun, RendersAContainerAlongAPathAndScoresAgainstTheTrueImages) {
  // 4 x 3 gallery frames 0.2 m apart at 64 px, compressed.
  const sea::testing::SmallCapture capture = sea::testing::RenderGrid(4, 3, 0.2, 64);
  const fs::path root = sea::testing::TempPath("soi_novel_view_run");
  fs::create_directories(root);
  const fs::path container = root / "sea.soi";
  ASSERT_TRUE(sea::Compress(capture.Input(), sea::CompressOptions(), container.string()).ok());
  {
    std::ofstream path(root / "path.csv");
    path << "x,y\n1.1,1.1\n1.5,1.3\n";
  }

  RenderRunOptions o;
  o.input = container.string();
  o.path = (root / "path.csv").string();
  o.scene = std::string(SOI_SCENES_DIR) + "/gallery.yaml";
  o.out = (root / "out").string();
  o.size = "64x64";
  o.step_m = 0.1;
  o.progress.write = [](std::string_view) {};
  // A mid-grey true image that sees every pixel: the scores are finite and the plumbing shows.
  int created = 0, rendered = 0;
  o.true_images = [&](const scene::Scene& scene) -> Result<TrueImageFn> {
    EXPECT_EQ(scene.name, capture.scene.name);
    ++created;
    return TrueImageFn(
        [&rendered](const camera::CameraModel& camera, const geom::SE3d&, TrueImage* out) {
          ++rendered;
          out->rgb = image::Image(camera.width(), camera.height(), image::PixelFormat::kRgb8);
          for (int y = 0; y < camera.height(); ++y)
            std::fill_n(out->rgb.row(y), 3 * camera.width(), std::uint8_t{128});
          out->seen.assign(static_cast<std::size_t>(camera.width() * camera.height()), 1);
          return Status::Ok();
        });
  };
  auto s = RunRender(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(created, 1);
  EXPECT_EQ(s->frames, 5u);  // 0.447 m every 0.1 m
  EXPECT_EQ(rendered, static_cast<int>(s->frames - s->without_images));
  EXPECT_TRUE(s->through_cut);
  EXPECT_TRUE(s->scored);
  EXPECT_GT(s->mean_psnr_db, 0);
  EXPECT_TRUE(fs::exists(root / "out" / "frame_00000.png"));
  EXPECT_TRUE(fs::exists(root / "out" / "index.html"));
  std::ifstream f(s->frames_json_path);
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["format"], "soi-render");
  EXPECT_EQ(j["frames"].size(), s->frames);
  EXPECT_EQ(j["summary"]["source"], "container through the prefetcher's cut");
  EXPECT_EQ(j["summary"]["truth_frames_scored"], s->truth_frames_scored);
  EXPECT_TRUE(j["summary"].contains("prefetch"));

  // Scored in a map frame 5 cm and 2 degrees off the world: each true image is asked at the
  // map's pose of the view moved into the world, the world-frame score beside it.
  std::vector<geom::SE3d> asked;
  o.true_images = [&asked](const scene::Scene&) -> Result<TrueImageFn> {
    return TrueImageFn(
        [&asked](const camera::CameraModel& camera, const geom::SE3d& T, TrueImage* out) {
          asked.push_back(T);
          out->rgb = image::Image(camera.width(), camera.height(), image::PixelFormat::kRgb8);
          for (int y = 0; y < camera.height(); ++y)
            std::fill_n(out->rgb.row(y), 3 * camera.width(), std::uint8_t{128});
          out->seen.assign(static_cast<std::size_t>(camera.width() * camera.height()), 1);
          return Status::Ok();
        });
  };
  const geom::SE3d map_in_world(
      geom::SE3d::Quat(Eigen::AngleAxisd(2 * M_PI / 180, Eigen::Vector3d::UnitZ())),
      geom::Vec3d(0.05, -0.03, 0));
  o.truth_from_map = map_in_world;
  auto framed = RunRender(o);
  ASSERT_TRUE(framed.ok()) << framed.status().ToString();
  ASSERT_EQ(asked.size(), 2 * (framed->frames - framed->without_images));
  for (std::size_t k = 0; k + 1 < asked.size(); k += 2) {
    // Map frame first (moved into the world), then the world frame (the view pose as asked).
    const geom::SE3d moved = map_in_world * asked[k + 1];
    EXPECT_LT((asked[k].translation() - moved.translation()).norm(), 1e-12);
    EXPECT_LT(asked[k].rotation().angularDistance(moved.rotation()), 1e-12);
  }
  EXPECT_DOUBLE_EQ(framed->mean_psnr_db_world_frame, framed->mean_psnr_db);  // grey both ways
  std::ifstream ff(framed->frames_json_path);
  const nlohmann::json fj = nlohmann::json::parse(ff);
  EXPECT_EQ(fj["summary"]["truth_frame"], "map (its datum taken out)");
  EXPECT_NEAR(fj["summary"]["truth_from_map"]["yaw_deg"].get<double>(), 2.0, 1e-9);
  o.truth_from_map.reset();

  // A container carries its own poses: the truth's are refused, naming them.
  o.true_pose = [](double) { return TruePose{}; };
  auto refused = RunRender(o);
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("true_pose"), std::string::npos);
  std::error_code ec;
  fs::remove_all(root, ec);
}

}  // namespace
}  // namespace soi::novel_view
