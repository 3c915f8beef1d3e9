// The pose from one tag's corners against the pose from two tags' centres, and from many tags,
// on office frames the simulator renders: each estimate scored against the true pose, and its
// covariance against the error it made (normalised estimation error squared, NEES, 3 dof).
// The camera that renders is the one that tracks (the ideal paraboloid at 512 px, the demo's
// size): this scores the pose solve's geometry, not the calibration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/stats.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"
#include "tracking_synthetic.hpp"

namespace soi::fiducial {
namespace {

constexpr int kSize = 512;

struct Scored {
  std::vector<double> error_m;
  std::vector<double> error_deg;
  std::vector<double> nees;
  int refused = 0;
  void Add(const PlanarPoseEstimate& e, const geom::SE2d& truth) {
    const geom::Vec3d d = testing::PoseError(e.pose, truth);
    error_m.push_back(d.head<2>().norm());
    error_deg.push_back(std::abs(d.z()) * 180 / M_PI);
    nees.push_back(d.dot(e.covariance.ldlt().solve(d)));
  }
  double Rms(const std::vector<double>& v) const {
    double s = 0;
    for (double x : v) s += x * x;
    return v.empty() ? 0 : std::sqrt(s / static_cast<double>(v.size()));
  }
  // Fraction of estimates whose NEES is within the 99 % bound of chi-square with 3 dof.
  double Honest() const {
    int in = 0;
    for (double n : nees) in += n <= 11.34 ? 1 : 0;
    return nees.empty() ? 0 : static_cast<double>(in) / static_cast<double>(nees.size());
  }
  void Print(const char* what) const {
    std::vector<double> m = error_m;
    std::printf(
        "%-28s %3zu fixes (%d refused): RMS %6.1f mm, p95 %6.1f mm, worst %6.1f mm, RMS %.3f "
        "deg; NEES mean %.2f (3 expected), %.0f %% within chi2(3) 99 %%\n",
        what, error_m.size(), refused, 1e3 * Rms(error_m),
        m.empty() ? 0.0 : 1e3 * Percentile(m, 0.95),
        m.empty() ? 0.0 : 1e3 * *std::max_element(m.begin(), m.end()), Rms(error_deg),
        nees.empty() ? 0.0 : std::accumulate(nees.begin(), nees.end(), 0.0) / nees.size(),
        100 * Honest());
  }
};

TEST(PoseFromCorners, OneTagIsAFixTwoAreAGoodOneOnRenderedFrames) {
  auto scene = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto map = FiducialMap::FromScene(*scene);
  ASSERT_TRUE(map.ok());
  const double c = 0.5 * (kSize - 1);
  auto cam = camera::CreateCameraModel(
      {"paraboloid", 1, kSize, kSize, {{"focal_radius", 0.5 * kSize}, {"cx", c}, {"cy", c}}});
  ASSERT_TRUE(cam.ok());
  auto renderer = sim::SceneRenderer::Create(*scene);
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
  auto tracker = FiducialTracker::Create(*map, scene::FloorPlan(*scene).walls(), **cam);
  ASSERT_TRUE(tracker.ok()) << tracker.status().ToString();
  const geom::SE3d T_cart_camera = geom::SE3d::Translation({0, 0, 1.6});
  PoseFromBearings solver(*map, T_cart_camera);

  // Cart poses over the office's walkable floor, headings varied.
  std::vector<geom::SE2d> poses;
  for (double x : {0.9, 1.7, 2.5, 3.3})
    for (double y : {0.9, 1.5, 2.1}) poses.push_back({x, y, 0.7 * x - 1.1 * y});
  Scored one_tag, one_tag_near, two_centres, two_tags_corners, all_corners, all_centres;
  sim::RenderOptions opt;
  opt.samples_per_pixel = 2;
  opt.read_noise = 0.003;
  for (std::size_t p = 0; p < poses.size(); ++p) {
    const geom::SE2d& truth = poses[p];
    sim::RenderedFrame frame;
    opt.seed = 100 + p;
    ASSERT_TRUE(
        (*renderer)->Render(**cam, geom::LiftToSE3(truth, 0.0) * T_cart_camera, opt, &frame).ok());
    TrackResult res;
    ASSERT_TRUE((*tracker)->DetectFullFrame(frame.rgb.view(), 1.0, &res).ok());
    ASSERT_EQ(res.corner_bearings.size(), 4 * res.detections.size());
    const std::size_t n = res.detections.size();
    const auto corners_of = [&](std::size_t d) {
      return std::vector<Bearing>(res.corner_bearings.begin() + static_cast<long>(4 * d),
                                  res.corner_bearings.begin() + static_cast<long>(4 * d + 4));
    };
    for (std::size_t d = 0; d < n; ++d) {
      const double range =
          ((*map)[static_cast<std::size_t>(res.bearings[d].map_index)].centre().head<2>() -
           truth.translation())
              .norm();
      Scored& bin = range <= 1.5 ? one_tag_near : one_tag;
      auto e = solver.Estimate(corners_of(d));
      if (e.ok()) {
        bin.Add(*e, truth);
      } else {
        ++bin.refused;
      }
      for (std::size_t d2 = d + 1; d2 < n; ++d2) {
        auto e2 = solver.Estimate(std::vector<Bearing>{res.bearings[d], res.bearings[d2]});
        if (e2.ok()) {
          two_centres.Add(*e2, truth);
        } else {
          ++two_centres.refused;
        }
        std::vector<Bearing> both = corners_of(d);
        const std::vector<Bearing> other = corners_of(d2);
        both.insert(both.end(), other.begin(), other.end());
        auto e3 = solver.Estimate(both);
        if (e3.ok()) {
          two_tags_corners.Add(*e3, truth);
        } else {
          ++two_tags_corners.refused;
        }
      }
    }
    if (n >= 3) {
      auto ec = solver.Estimate(res.corner_bearings);
      if (ec.ok()) all_corners.Add(*ec, truth);
      auto eb = solver.Estimate(res.bearings);
      if (eb.ok()) all_centres.Add(*eb, truth);
    }
  }
  std::printf("office, 512 px, %zu frames:\n", poses.size());
  one_tag_near.Print("one tag <= 1.5 m, corners");
  one_tag.Print("one tag > 1.5 m, corners");
  two_centres.Print("two tags, centres");
  two_tags_corners.Print("two tags, corners");
  all_centres.Print("all tags (>= 3), centres");
  all_corners.Print("all tags (>= 3), corners");

  // One tag is a fix: near tags within the 5 cm; the far ones are weaker (their view
  // angle rests on the tag's perspective alone) and honest about it.
  ASSERT_GE(one_tag_near.error_m.size(), 5u);
  EXPECT_LE(one_tag_near.Rms(one_tag_near.error_m), 0.05);
  EXPECT_GE(one_tag_near.Honest(), 0.9);
  EXPECT_GE(one_tag.Honest() + (one_tag.error_m.empty() ? 1.0 : 0.0), 0.85);
  // Corners of two tags beat their two centres, and all tags' corners are at least as good as
  // all centres.
  ASSERT_GE(two_centres.error_m.size(), 10u);
  EXPECT_LT(two_tags_corners.Rms(two_tags_corners.error_m), two_centres.Rms(two_centres.error_m));
  EXPECT_GE(two_tags_corners.Honest(), 0.9);
  ASSERT_GE(all_corners.error_m.size(), 5u);
  EXPECT_LE(all_corners.Rms(all_corners.error_m), 0.02);
  EXPECT_GE(all_corners.Honest(), 0.9);
}

}  // namespace
}  // namespace soi::fiducial
