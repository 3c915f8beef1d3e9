// The viewer on a real (small) capture: soi-sim-capture renders 32 images of the gallery; the
// view source's reconstruction is compared with the ray tracer at the same pose, the capture
// hull is enforced, `soi walk --headless` writes the source's frames, and under Xvfb a scripted
// `soi walk` window shows the view and the overlay.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include "soi/common/image/metrics.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/render/views.hpp"
#include "soi/host/viewer/view_source.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::viewer {
namespace {

namespace fs = std::filesystem;

int Shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

class ViewerSourceTest : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs each test in a process of its own, in parallel: one folder per process.
    run_ = new fs::path(fs::path(testing::TempDir()) / ("viewer_run-" + std::to_string(getpid())));
    fs::remove_all(*run_);
    // Rows 0.4 m apart over x 0.6-3.4, y 0.6-2.2 of the hall. The viewer's reconstruction is
    // under test, not the poses nor the intrinsics: the true poses and the true camera, as
    // labelled oracles.
    const std::string cmd = std::string(SOI_SIM_CAPTURE) +
                            " --scene gallery --spacing 0.4 --size 256 --region 0.4 0.4 3.4 2.2"
                            " --live-pose truth --intrinsics oracle --threads 2 --out " +
                            run_->string() + " > /dev/null 2>&1";
    ASSERT_EQ(Shell(cmd), 0) << cmd;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*run_);
    delete run_;
  }
  static fs::path* run_;

  // The ray tracer's picture of the view `pose` (the same planar camera the viewer uses).
  static image::Image Truth(const CaptureViewSource& src, const ViewerPose& pose, int w, int h) {
    auto scene = scene::LoadScene(fs::path(SOI_SCENES_DIR) / "gallery.yaml");
    EXPECT_TRUE(scene.ok());
    render::ViewSpec spec;
    spec.kind = render::ViewKind::kPlanar;
    spec.width = w;
    spec.height = h;
    spec.fov_deg = pose.fov_deg;
    spec.pitch_deg = pose.pitch_deg;
    auto capture = camera::CreateCameraModel(
        {"paraboloid", 1, 64, 64, {{"focal_radius", 30}, {"cx", 31.5}, {"cy", 31.5}}});
    EXPECT_TRUE(capture.ok());
    auto cam = render::MakeViewCamera(spec, **capture);
    EXPECT_TRUE(cam.ok());
    auto tracer = sim::SceneRenderer::Create(*scene);
    EXPECT_TRUE(tracer.ok());
    sim::RenderOptions ro;
    ro.threads = 2;
    sim::RenderedFrame frame;
    const geom::SE3d pose_w =
        render::ViewPose(spec, geom::Vec3d(pose.x, pose.y, src.eye_height_m()),
                         pose.yaw_deg * std::numbers::pi / 180.0);
    EXPECT_TRUE((*tracer)->Render(**cam, pose_w, ro, &frame).ok());
    return std::move(frame.rgb);
  }
};
fs::path* ViewerSourceTest::run_ = nullptr;

TEST_F(ViewerSourceTest, ReconstructionMatchesTheRayTracerBetweenCapturePoints) {
  auto src = CaptureViewSource::Open(*run_);
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  // Amid a triangle of capture points (0.6 + 0.4 k), looking down the hall and 30 degrees down:
  // the paraboloid sees the lower hemisphere only, so a view above the horizon stays black.
  const ViewerPose pose{1.55, 1.25, 10, -30, 60};
  auto view = (*src)->Render(pose, 160, 120);
  ASSERT_TRUE(view.ok()) << view.status().ToString();
  EXPECT_EQ(view->kind, nav::LocateKind::kInside);
  EXPECT_FALSE(view->clamped);
  EXPECT_EQ(view->sources, 3);
  EXPECT_EQ(view->loaded, 3u);
  EXPECT_GT(view->covered, 0.95);
  const image::Image truth = Truth(**src, pose, 160, 120);
  auto psnr = image::ComputePsnr(view->rgb.view(), truth.view());
  ASSERT_TRUE(psnr.ok());
  std::printf("viewer reconstruction vs ray tracer: PSNR %.2f dB\n", psnr->psnr);
  EXPECT_GT(psnr->psnr, 22.0);  // 25.9 dB measured
  // The same pose again comes from the cache.
  auto again = (*src)->Render(pose, 160, 120);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->loaded, 0u);
  EXPECT_EQ((*src)->Resident().size(), 3u);
}

// The feature warp in the viewer: `soi features` on the run, then the same view through its
// features (the proxy, which the scene has, taken where the features confirm it).
TEST_F(ViewerSourceTest, TheFeatureWarpRendersTheSameView) {
  const fs::path features = *run_ / "features.feat";
  const std::string cmd = std::string(SOI_CLI) + " features " + run_->string() +
                          "/dataset --source-spacing 0.5 --out " + features.string() +
                          " > /dev/null 2>&1";
  ASSERT_EQ(Shell(cmd), 0) << cmd;
  CaptureSourceOptions o;
  o.features = features;
  auto src = CaptureViewSource::Open(*run_, o);
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  EXPECT_NE((*src)->Describe().find("feature warp"), std::string::npos) << (*src)->Describe();
  const ViewerPose pose{1.55, 1.25, 10, -30, 60};
  auto view = (*src)->Render(pose, 160, 120);
  ASSERT_TRUE(view.ok()) << view.status().ToString();
  const image::Image truth = Truth(**src, pose, 160, 120);
  auto psnr = image::ComputePsnr(view->rgb.view(), truth.view());
  ASSERT_TRUE(psnr.ok());
  auto plain = CaptureViewSource::Open(*run_);
  ASSERT_TRUE(plain.ok());
  auto proxy_view = (*plain)->Render(pose, 160, 120);
  ASSERT_TRUE(proxy_view.ok());
  auto proxy_psnr = image::ComputePsnr(proxy_view->rgb.view(), truth.view());
  ASSERT_TRUE(proxy_psnr.ok());
  std::printf("viewer, feature warp vs ray tracer: PSNR %.3f dB (proxy warp %.3f dB)\n", psnr->psnr,
              proxy_psnr->psnr);
  EXPECT_GT(psnr->psnr, proxy_psnr->psnr - 0.5);
  // A features file of another run is refused by name.
  o.features = *run_ / "no-such.feat";
  auto missing = CaptureViewSource::Open(*run_, o);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no-such.feat"), std::string::npos);
}

TEST_F(ViewerSourceTest, OutsideTheCaptureHullIsFlaggedAndNotWalkable) {
  auto src = CaptureViewSource::Open(*run_);
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  EXPECT_TRUE((*src)->Walkable({1.55, 1.25}));
  EXPECT_FALSE((*src)->Walkable({4.2, 1.0}));   // walkable floor, beyond the capture
  EXPECT_FALSE((*src)->Walkable({-1.0, 1.0}));  // outside the building
  auto view = (*src)->Render(ViewerPose{4.2, 1.0, 0, 0, 60}, 64, 48);
  ASSERT_TRUE(view.ok()) << view.status().ToString();
  EXPECT_TRUE(view->clamped);
  EXPECT_GT(view->clamp_distance_m, 0.5);
  EXPECT_FALSE((*src)->Render(ViewerPose{1, 1, 0, 0, 200}, 64, 48).ok());
  EXPECT_FALSE((*src)->Render(ViewerPose{1, 1, 0, 0, 60}, 4, 48).ok());
}

TEST_F(ViewerSourceTest, OpenErrorsNameThePath) {
  auto src = CaptureViewSource::Open(*run_ / "nothing");
  ASSERT_FALSE(src.ok());
  EXPECT_NE(src.status().message().find("nothing"), std::string::npos);
}

// The headless frames are the source's renders of the path's poses.
TEST_F(ViewerSourceTest, HeadlessWritesTheSourcesFrames) {
  const fs::path dir = fs::path(testing::TempDir()) / "viewer_headless";
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream f(dir / "path.csv");
    f << "t_s,x,y,yaw_deg,pitch_deg,fov_deg\n0,1.55,1.25,10,0,60\n0.1,1.6,1.25,20,5,50\n";
  }
  const std::string cmd = std::string(SOI_CLI) + " walk " + run_->string() +
                          " --headless --size 96x64 --path " + (dir / "path.csv").string() +
                          " --out " + (dir / "frames").string() + " > /dev/null 2>&1";
  ASSERT_EQ(Shell(cmd), 0) << cmd;
  auto src = CaptureViewSource::Open(*run_);
  ASSERT_TRUE(src.ok());
  auto png = image::ReadPng(dir / "frames" / "frame_00001.png");
  ASSERT_TRUE(png.ok()) << png.status().ToString();
  auto view = (*src)->Render(ViewerPose{1.6, 1.25, 20, 5, 50}, 96, 64);
  ASSERT_TRUE(view.ok());
  auto psnr = image::ComputePsnr(png->view(), view->rgb.view());
  ASSERT_TRUE(psnr.ok());
  EXPECT_TRUE(std::isinf(psnr->psnr)) << psnr->psnr;
  EXPECT_FALSE(fs::exists(dir / "frames" / "frame_00002.png"));
  fs::remove_all(dir);
}

// A scripted window under Xvfb (Mesa's software OpenGL): the screenshot shows the view where no
// overlay covers it, the mini-map's dark panel in the bottom-right corner, and the stats text.
TEST_F(ViewerSourceTest, ScreenshotUnderXvfbShowsTheViewAndTheOverlay) {
  if (Shell("command -v xvfb-run > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "xvfb-run not installed (Debian package xvfb): no X server for the window";
  const fs::path dir = fs::path(testing::TempDir()) / "viewer_shot";
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream f(dir / "walk.script");
    // Start at the capture point nearest the centre; walk forward, turn and look down (the
    // paraboloid sees below the horizon) with the mouse.
    f << "0 record on\n1 down forward\n10 up forward\n12 drag -40 150\n14 wheel 1\n";
  }
  const std::string cmd = "xvfb-run -a -s '-screen 0 640x480x24' " + std::string(SOI_CLI) +
                          " walk " + run_->string() + " --size 400x300 --script " +
                          (dir / "walk.script").string() + " --frames 16 --fps 30 --screenshot " +
                          (dir / "shot.png").string() + " --record " + (dir / "path.csv").string() +
                          " > " + (dir / "log.txt").string() + " 2>&1";
  const int rc = Shell(cmd);
  if (rc == 7) GTEST_SKIP() << "no X server or OpenGL under xvfb-run (soi walk exit 7)";
  ASSERT_EQ(rc, 0) << cmd;
  auto shot = image::ReadPng(dir / "shot.png");
  ASSERT_TRUE(shot.ok()) << shot.status().ToString();
  ASSERT_EQ(shot->width(), 400);
  ASSERT_EQ(shot->height(), 300);

  // The recorded path's last pose, rendered headless, is what the window showed.
  auto path = ReadPath(dir / "path.csv", 30, 60);
  ASSERT_TRUE(path.ok()) << path.status().ToString();
  auto src = CaptureViewSource::Open(*run_);
  ASSERT_TRUE(src.ok());
  auto view = (*src)->Render(path->back().pose, 400, 300);
  ASSERT_TRUE(view.ok());
  // Region clear of the overlay: the right half's top, above the mini-map.
  double diff = 0, lum = 0;
  int n = 0;
  for (int y = 10; y < 80; ++y)
    for (int x = 260; x < 390; ++x, ++n)
      for (int c = 0; c < 3; ++c) {
        diff += std::abs(int(shot->view().row(y)[3 * x + c]) - int(view->rgb.row(y)[3 * x + c]));
        lum += shot->view().row(y)[3 * x + c];
      }
  EXPECT_GT(lum / (3.0 * n), 10.0) << "the view region is black";
  EXPECT_LT(diff / (3.0 * n), 2.0) << "the window's view differs from the headless render";
  // The mini-map panel: dark blue-grey, unlike the view, with light wall lines and dots.
  int panel = 0, bright = 0;
  for (int y = 300 - 130; y < 300 - 25; ++y)
    for (int x = 400 - 130; x < 400 - 25; ++x) {
      const std::uint8_t* p = shot->view().row(y) + 3 * x;
      panel += p[0] < 60 && p[1] < 60 && p[2] < 70 && p[2] >= p[0];
      bright += p[0] > 150 && p[1] > 150 && p[2] > 150;
    }
  EXPECT_GT(panel, 3000) << "no mini-map panel";
  EXPECT_GT(bright, 20) << "no walls or points on the mini-map";
  // The stats text: light pixels in the top-left panel.
  int text = 0;
  for (int y = 8; y < 40; ++y)
    for (int x = 8; x < 200; ++x) text += shot->view().row(y)[3 * x] > 200;
  EXPECT_GT(text, 50) << "no overlay text";
  fs::copy_file(dir / "shot.png", fs::path(testing::TempDir()) / "viewer_screenshot.png",
                fs::copy_options::overwrite_existing);
}

}  // namespace
}  // namespace soi::viewer
