// A fiducial plan of the office checked by a rendered capture: frames ray-traced at a coarse grid
// of walkable viewpoints in the planned scene, the fiducials detected by the cart's tracker on the
// whole frame, poses from the cart's estimator; each bound holds against the true error and most
// viewpoints meet the plan's target.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/eval/plan_verify.hpp"
#include "soi/host/planning/planner.hpp"

namespace soi::planning {
namespace {

TEST(PlanVerify, ARenderedCaptureOfTheOfficePlanKeepsItsBound) {
  auto office = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
  ASSERT_TRUE(office.ok()) << office.status().ToString();
  auto cam = camera::CreateCameraModel(
      {"paraboloid", 1, 1024, 1024, {{"focal_radius", 512}, {"cx", 511.5}, {"cy", 511.5}}});
  ASSERT_TRUE(cam.ok());
  PlannerOptions o;
  o.target_bound_m = 0.03;
  o.viewpoint_spacing_m = 0.6;  // a coarse plan: the rendered check is what is tested
  auto plan = PlanFiducials(*office, **cam, o);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  scene::Scene planned = *office;
  planned.fiducials = ToFiducials(plan->candidates, plan->planned.chosen, o);

  VerifyOptions vo;
  vo.viewpoint_spacing_m = 0.8;
  vo.target_bound_m = o.target_bound_m;
  vo.samples_per_pixel = 1;
  // The cart's detector on these frames is off by about half a pixel in each axis (measured:
  // mean (-0.47, +0.50) px over the office frames, one in five detections more than 1 px off),
  // so 1 px is not an honest bound for it; 2 px is.
  vo.pixel_bound_px = 2.0;
  auto v = VerifyPlan(planned, **cam, vo);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  const double n = static_cast<double>(v->viewpoints.size());
  std::printf(
      "office plan (%zu fiducials), %zu rendered viewpoints: %d posed, %d bounded; bound within "
      "%.0f mm at %.1f %%, true error within the bound at %.1f %% of the bounded, median bound / "
      "true error %.2f; %.1f s\n",
      plan->planned.chosen.size(), v->viewpoints.size(), v->estimated, v->bounded,
      vo.target_bound_m * 1e3, 100 * v->fraction_meets, 100 * v->fraction_within,
      v->bound_over_true_error_median, v->seconds);
  ASSERT_GE(v->viewpoints.size(), 8u);
  EXPECT_GE(v->bounded, 0.9 * n);
  EXPECT_GE(v->fraction_within, 0.999);
  EXPECT_GE(v->fraction_meets, 0.8);
  for (const VerifiedViewpoint& p : v->viewpoints) {
    std::printf("  (%.2f, %.2f) heading %.2f: %d detected, bound %.1f mm, true error %.1f mm\n",
                p.position.x(), p.position.y(), p.heading, p.detected, p.bound_m * 1e3,
                p.true_error_m * 1e3);
    if (!p.estimated) continue;
    EXPECT_GE(p.detected, 2);
    EXPECT_LT(p.true_error_m, 0.05) << p.position.transpose();
  }
}

TEST(PlanVerify, OptionsAreValidatedByName) {
  VerifyOptions o;
  o.viewpoint_spacing_m = 0;
  EXPECT_NE(o.Validate().message().find("viewpoint_spacing_m"), std::string::npos);
  o = {};
  o.samples_per_pixel = 0;
  EXPECT_NE(o.Validate().message().find("samples_per_pixel"), std::string::npos);
}

}  // namespace
}  // namespace soi::planning
