// The viewer on a compressed sea: GIVEN a small gallery capture compressed by host/sea, WHEN the
// viewer walks it through the prefetcher's cut, THEN the view between capture points matches the
// ray tracer, the cache states follow the cut (every point at full resolution once a generous
// budget has caught up; a tight budget keeps only the images around the viewer), `soi walk
// SEA.soi --headless` writes the source's frames (PNGs and an mp4), and under Xvfb a scripted
// window shows the scene, the overlay and the mini-map, starting with a view slightly down.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "soi/common/image/metrics.hpp"
#include "soi/common/image/png.hpp"
#include "soi/host/viewer/walk.hpp"
#include "viewer_sea_fixture.hpp"

namespace soi::viewer {
namespace {

using testing::CompareBox;
using testing::kImageMb;
using testing::SeaFixture;
using testing::Shell;

class ViewerSeaTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { f_ = testing::MakeSeaFixture("viewer_sea"); }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(f_->dir);
    delete f_;
  }
  static std::unique_ptr<SeaViewSource> Open(SeaSourceOptions o = {}) {
    if (o.wait_idle_s == 0) o.wait_idle_s = 10;
    auto s = SeaViewSource::Open(f_->sea, o);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(*s) : nullptr;
  }
  static SeaFixture* f_;
};
SeaFixture* ViewerSeaTest::f_ = nullptr;

std::size_t Count(const std::vector<CacheState>& v, CacheState s) {
  return static_cast<std::size_t>(std::count(v.begin(), v.end(), s));
}

TEST_F(ViewerSeaTest, ReconstructionFromTheCutMatchesTheRayTracer) {
  auto src = Open();
  ASSERT_NE(src, nullptr);
  EXPECT_NE(src->Describe().find("24 images"), std::string::npos) << src->Describe();
  // Amid a triangle of capture points, looking down the hall and 25 degrees down.
  const ViewerPose pose{1.75, 1.35, 10, -25, 60};
  auto view = src->Render(pose, 160, 120, {0.3, 0});
  ASSERT_TRUE(view.ok()) << view.status().ToString();
  EXPECT_EQ(view->kind, nav::LocateKind::kInside);
  EXPECT_FALSE(view->clamped);
  EXPECT_EQ(view->sources, 3);
  EXPECT_EQ(view->missing, 0);
  EXPECT_GT(view->covered, 0.95);
  // The cut caught up with a budget for every image: the triangle's images at their leaves.
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(view->leaf_levels[static_cast<std::size_t>(i)], 1);
    EXPECT_EQ(view->levels[static_cast<std::size_t>(i)],
              view->leaf_levels[static_cast<std::size_t>(i)]);
  }
  const image::Image truth = testing::Truth(*f_, pose, src->eye_height_m(), 160, 120);
  auto psnr = image::ComputePsnr(view->rgb.view(), truth.view());
  ASSERT_TRUE(psnr.ok());
  std::printf("viewer on the sea vs ray tracer: PSNR %.2f dB\n", psnr->psnr);
  EXPECT_GT(psnr->psnr, 20.0);

  const std::vector<CacheState> states = src->CacheStates();
  ASSERT_EQ(states.size(), 24u);
  EXPECT_EQ(Count(states, CacheState::kFull), 24u);
  EXPECT_EQ(src->Resident().size(), 24u);
  const std::optional<PrefetchInfo> pf = src->Prefetch();
  ASSERT_TRUE(pf.has_value());
  EXPECT_EQ(pf->total_images, 24u);
  EXPECT_EQ(pf->cached_images, 24u);
  EXPECT_EQ(pf->load_errors, 0u);
  EXPECT_GT(pf->bytes_read, 0u);
  EXPECT_LE(pf->cached_bytes, pf->budget_bytes);
  EXPECT_GE(pf->tree_depth, 3);
}

// A budget of eight images holds the root's chain and the images around the viewer; walking to
// the other end of the hall moves them there.
TEST_F(ViewerSeaTest, ATightBudgetKeepsTheImagesAroundTheViewer) {
  SeaSourceOptions o;
  o.budget_mb = 8.5 * kImageMb;
  auto src = Open(o);
  ASSERT_NE(src, nullptr);
  auto nearest = [&](double x, double y) {
    std::size_t best = 0;
    double d = 1e9;
    const MapInfo& m = src->map();
    for (std::size_t i = 0; i < m.capture_points.size(); ++i) {
      const double di = (m.capture_points[i] - geom::Vec2d(x, y)).norm();
      if (di < d) d = di, best = i;
    }
    return best;
  };
  for (const auto& [x, y] : {std::pair{0.9, 0.9}, std::pair{2.7, 1.9}}) {
    const ViewerPose pose{x, y, 45, -20, 60};
    auto view = src->Render(pose, 64, 48, {0, 0});
    ASSERT_TRUE(view.ok()) << view.status().ToString();
    // Render waits for the cut at this viewer; a second frame draws from it.
    view = src->Render(pose, 64, 48, {0, 0});
    ASSERT_TRUE(view.ok()) << view.status().ToString();
    EXPECT_GT(view->covered, 0.5);
    const std::vector<CacheState> states = src->CacheStates();
    const std::size_t in_memory =
        Count(states, CacheState::kFull) + Count(states, CacheState::kCoarser);
    std::printf("viewer at (%.1f, %.1f): %zu full, %zu coarser, %zu not loaded\n", x, y,
                Count(states, CacheState::kFull), Count(states, CacheState::kCoarser),
                Count(states, CacheState::kNotLoaded));
    EXPECT_LE(in_memory, 8u);
    EXPECT_GE(in_memory, 3u);
    EXPECT_GE(Count(states, CacheState::kNotLoaded), 16u);
    EXPECT_NE(states[nearest(x, y)], CacheState::kNotLoaded) << "the image at the viewer";
    const std::optional<PrefetchInfo> pf = src->Prefetch();
    ASSERT_TRUE(pf.has_value());
    EXPECT_LE(pf->cached_bytes, pf->budget_bytes);
  }
  EXPECT_GT(src->Prefetch()->nodes_evicted, 0u);
}

TEST_F(ViewerSeaTest, OpenErrorsNameTheFileAndField) {
  auto missing = SeaViewSource::Open(f_->dir / "nothing.soi");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("nothing.soi"), std::string::npos);
  // A container compressed without a scene needs one named.
  auto bare = SeaViewSource::Open(f_->sea_without_scene);
  ASSERT_FALSE(bare.ok());
  EXPECT_NE(bare.status().message().find("scene_file"), std::string::npos)
      << bare.status().ToString();
  SeaSourceOptions o;
  o.scene = std::filesystem::path(SOI_SCENES_DIR) / "gallery.yaml";
  EXPECT_TRUE(SeaViewSource::Open(f_->sea_without_scene, o).ok());
  o.budget_mb = -1;
  EXPECT_FALSE(SeaViewSource::Open(f_->sea, o).ok());
  // A directory is a run, not a sea: the capture source's error names it.
  auto run = OpenViewSource(f_->dir, {});
  ASSERT_FALSE(run.ok());
  EXPECT_NE(run.status().message().find(f_->dir.string()), std::string::npos);
}

// `soi walk SEA.soi --headless`: the PNGs are the source's renders of the path's poses; a
// polyline path without pitch gets --pitch; an mp4 comes out of ffmpeg.
TEST_F(ViewerSeaTest, HeadlessWritesTheSourcesFramesAndAVideo) {
  const std::filesystem::path dir = f_->dir / "headless";
  std::filesystem::create_directories(dir);
  {
    std::ofstream p(dir / "path.csv");
    p << "t_s,x,y,yaw_deg,pitch_deg,fov_deg\n0,1.75,1.35,10,-25,60\n0.1,1.8,1.35,20,-30,50\n";
    std::ofstream y(dir / "path.yaml");
    y << "format_version: 1\npoints: [[1.0, 1.0], [2.0, 1.5]]\n";
  }
  const std::string soi = std::string(SOI_CLI) + " walk " + f_->sea.string();
  const std::string cmd = soi + " --headless --size 96x64 --path " + (dir / "path.csv").string() +
                          " --out " + (dir / "frames").string() + " > " +
                          (dir / "log.txt").string() + " 2>&1";
  ASSERT_EQ(Shell(cmd), 0) << cmd;
  std::stringstream log;
  log << std::ifstream(dir / "log.txt").rdbuf();
  EXPECT_NE(log.str().find("prefetcher: "), std::string::npos) << log.str();
  auto png = image::ReadPng(dir / "frames" / "frame_00001.png");
  ASSERT_TRUE(png.ok()) << png.status().ToString();
  EXPECT_FALSE(std::filesystem::exists(dir / "frames" / "frame_00002.png"));
  auto src = Open();
  ASSERT_NE(src, nullptr);
  auto view = src->Render(ViewerPose{1.8, 1.35, 20, -30, 50}, 96, 64);
  ASSERT_TRUE(view.ok());
  auto psnr = image::ComputePsnr(png->view(), view->rgb.view());
  ASSERT_TRUE(psnr.ok());
  EXPECT_TRUE(std::isinf(psnr->psnr)) << psnr->psnr;

  // The polyline, walked at 0.3 m/s, looks --pitch down.
  const std::string poly = soi + " --headless --size 96x64 --fps 2 --pitch -35 --path " +
                           (dir / "path.yaml").string() + " --out " + (dir / "poly").string() +
                           " > /dev/null 2>&1";
  ASSERT_EQ(Shell(poly), 0) << poly;
  auto first = image::ReadPng(dir / "poly" / "frame_00000.png");
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  const double yaw = std::atan2(0.5, 1.0) * 180 / std::numbers::pi;
  auto expected = src->Render(ViewerPose{1.0, 1.0, yaw, -35, 60}, 96, 64);
  ASSERT_TRUE(expected.ok());
  EXPECT_LT(CompareBox(*first, expected->rgb, 0, 0, 96, 64).mean_abs_diff, 0.5);

  if (Shell("command -v ffmpeg > /dev/null 2>&1") != 0) GTEST_SKIP() << "no ffmpeg on PATH";
  const std::string video = soi + " --headless --size 96x64 --path " + (dir / "path.csv").string() +
                            " --out " + (dir / "walk.mp4").string() + " > /dev/null 2>&1";
  ASSERT_EQ(Shell(video), 0) << video;
  EXPECT_GT(std::filesystem::file_size(dir / "walk.mp4"), 500u);
}

// A scripted window under Xvfb on the sea: the screenshot shows the scene (the view region
// equals a headless render of the recorded last pose, and is not black), the stats overlay and
// the mini-map; the walk started looking 20 degrees down.
TEST_F(ViewerSeaTest, ScreenshotUnderXvfbShowsTheSceneAndTheOverlay) {
  if (Shell("command -v xvfb-run > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "xvfb-run not installed (Debian package xvfb): no X server for the window";
  const std::filesystem::path dir = f_->dir / "shot";
  std::filesystem::create_directories(dir);
  {
    std::ofstream s(dir / "walk.script");
    s << "0 record on\n1 down forward\n8 up forward\n10 drag -30 0\n";
  }
  const std::string cmd = "xvfb-run -a -s '-screen 0 640x480x24' " + std::string(SOI_CLI) +
                          " walk " + f_->sea.string() + " --size 400x300 --script " +
                          (dir / "walk.script").string() + " --frames 12 --fps 30 --screenshot " +
                          (dir / "shot.png").string() + " --record " + (dir / "path.csv").string() +
                          " > " + (dir / "log.txt").string() + " 2>&1";
  const int rc = Shell(cmd);
  if (rc == 7) GTEST_SKIP() << "no X server or OpenGL under xvfb-run (soi walk exit 7)";
  ASSERT_EQ(rc, 0) << cmd;
  auto shot = image::ReadPng(dir / "shot.png");
  ASSERT_TRUE(shot.ok()) << shot.status().ToString();
  ASSERT_EQ(shot->width(), 400);
  ASSERT_EQ(shot->height(), 300);

  auto path = ReadPath(dir / "path.csv", 30, 60);
  ASSERT_TRUE(path.ok()) << path.status().ToString();
  ASSERT_GE(path->size(), 2u);
  EXPECT_DOUBLE_EQ(path->front().pose.pitch_deg, -20.0) << "the default view looks down";
  auto src = Open();
  ASSERT_NE(src, nullptr);
  auto view = src->Render(path->back().pose, 400, 300);
  ASSERT_TRUE(view.ok());
  // Clear of the overlay: right of the stats panel, above the mini-map.
  const testing::BoxStats box = CompareBox(*shot, view->rgb, 320, 10, 390, 140);
  EXPECT_GT(box.mean_level, 10.0) << "the view region is black";
  EXPECT_LT(box.mean_abs_diff, 2.0) << "the window's view differs from the headless render";
  // The scene under the horizon, in the middle of the view (left of the mini-map).
  EXPECT_GT(CompareBox(*shot, *shot, 100, 230, 250, 295).mean_level, 15.0);
  // The mini-map panel: dark blue-grey, with light walls and green (full resolution) points.
  int panel = 0, bright = 0, green = 0;
  for (int y = 300 - 130; y < 300 - 25; ++y)
    for (int x = 400 - 130; x < 400 - 25; ++x) {
      const std::uint8_t* p = shot->view().row(y) + 3 * x;
      panel += p[0] < 60 && p[1] < 60 && p[2] < 70 && p[2] >= p[0];
      bright += p[0] > 150 && p[1] > 150 && p[2] > 150;
      green += p[1] > 180 && p[0] < 120 && p[2] < 160;
    }
  EXPECT_GT(panel, 3000) << "no mini-map panel";
  EXPECT_GT(bright, 20) << "no walls on the mini-map";
  EXPECT_GT(green, 10) << "no capture points in memory on the mini-map";
  // The stats text (fps, cut, fetch queue, reads, levels): light pixels in the top-left panel.
  int text = 0;
  for (int y = 8; y < 120; ++y)
    for (int x = 8; x < 200; ++x) text += shot->view().row(y)[3 * x] > 200;
  EXPECT_GT(text, 150) << "no overlay text";
  std::filesystem::copy_file(
      dir / "shot.png", std::filesystem::path(::testing::TempDir()) / "viewer_sea_screenshot.png",
      std::filesystem::copy_options::overwrite_existing);
}

}  // namespace
}  // namespace soi::viewer
