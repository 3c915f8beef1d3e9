// Fiducial planning (host/planning) on the office scene: the plan meets its constraints at every
// achievable viewpoint with fewer fiducials than every candidate and no more than the sparsest
// uniform placement that meets them; and, verified with bearings noisy within their bounds and
// the cart's own estimator at random walkable positions, the bound holds against the truth.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "soi/common/fiducial/visibility.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/errormodel/error_model.hpp"
#include "soi/host/planning/planner.hpp"

namespace soi::planning {
namespace {

std::unique_ptr<camera::CameraModel> Camera() {
  return std::move(
             camera::CreateCameraModel({"paraboloid",
                                        1,
                                        1024,
                                        1024,
                                        {{"focal_radius", 512}, {"cx", 511.5}, {"cy", 511.5}}}))
      .value();
}

scene::Scene Office() {
  auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return *s;
}

// One plan of the office (3 cm target) for the tests below.
const Result<PlanResult>& OfficePlan() {
  static const Result<PlanResult> plan = [] {
    PlannerOptions o;
    o.target_bound_m = 0.03;
    return PlanFiducials(Office(), *Camera(), o);
  }();
  return plan;
}

TEST(FiducialPlanning, MeetsTheTargetWithFewerFiducialsThanAUniformPlacement) {
  const PlannerOptions o;
  const Result<PlanResult>& r = OfficePlan();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  std::printf(
      "office: %zu candidates, %zu viewpoints (%d unachievable); planned %zu fiducials "
      "(worst bound %.1f mm, median %.1f mm); uniform every %d-th: %zu fiducials "
      "(worst %.1f mm); ratio %.2f; %.1f s\n",
      r->candidates.size(), r->planned.viewpoints.size(), r->planned.unachievable,
      r->planned.chosen.size(), r->planned.worst_bound_m * 1e3, r->planned.median_bound_m * 1e3,
      r->uniform_step, r->uniform.chosen.size(), r->uniform.worst_bound_m * 1e3,
      static_cast<double>(r->uniform.chosen.size()) / r->planned.chosen.size(), r->seconds);
  EXPECT_TRUE(r->planned.meets);
  EXPECT_LT(r->planned.unachievable, static_cast<int>(r->planned.viewpoints.size()) / 10);
  EXPECT_LT(r->planned.chosen.size(), r->candidates.size());
  ASSERT_GT(r->uniform_step, 0) << "no uniform placement meets the target";
  EXPECT_LE(r->planned.chosen.size(), r->uniform.chosen.size());
  for (const ViewpointResult& v : r->planned.viewpoints) {
    if (!v.ok) continue;
    EXPECT_GE(v.visible, o.min_visible);
    EXPECT_LE(v.bound_m, o.target_bound_m);
  }
}

TEST(FiducialPlanning, APlanVerifiedWithNoisyBearingsKeepsItsBound) {
  const scene::Scene office = Office();
  const auto cam = Camera();
  const PlannerOptions o;
  const Result<PlanResult>& r = OfficePlan();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::vector<scene::Fiducial> fids = ToFiducials(r->candidates, r->planned.chosen, o);
  auto map = fiducial::FiducialMap::FromFiducials(fids);
  ASSERT_TRUE(map.ok());
  const scene::FloorPlan plan(office);
  fiducial::VisibilityOptions vo;
  vo.min_footprint_px = o.min_footprint_px;
  const fiducial::VisibilityPredictor predictor(*map, plan.walls(), *cam, vo);
  const geom::SE3d mount = geom::SE3d::Translation({0, 0, o.camera_height_m});
  fiducial::PoseFromBearings solver(*map, mount);
  std::mt19937_64 rng(21);
  const Eigen::AlignedBox3d box = plan.Bounds();
  std::uniform_real_distribution<double> ux(box.min().x(), box.max().x()),
      uy(box.min().y(), box.max().y()), ut(-M_PI, M_PI), u01(0, 1);
  int n = 0, within = 0, meets = 0;
  while (n < 300) {
    const geom::SE2d cart{ux(rng), uy(rng), ut(rng)};
    if (!plan.IsWalkable({cart.x, cart.y})) continue;
    const geom::SE3d T = geom::LiftToSE3(cart, 0.0) * mount;
    std::vector<fiducial::PredictedTag> tags;
    predictor.Predict(T, &tags);
    std::vector<fiducial::Bearing> bearings;
    std::vector<double> eps;
    for (const auto& t : tags) {
      const double e = errormodel::AngularBound(*cam, t.centre_px, o.pixel_bound_px);
      // The true ray turned by up to e about a random perpendicular axis.
      const Vec3d b = t.direction.normalized();
      const Vec3d a = std::abs(b.z()) < 0.9 ? Vec3d::UnitZ() : Vec3d::UnitX();
      const Vec3d e1 = b.cross(a).normalized(), e2 = b.cross(e1);
      const double phi = 2 * M_PI * u01(rng);
      fiducial::Bearing br;
      br.map_index = t.map_index;
      br.direction = Eigen::AngleAxisd(e * u01(rng), std::cos(phi) * e1 + std::sin(phi) * e2) * b;
      br.sigma_rad = e / 2;
      bearings.push_back(br);
      eps.push_back(e);
    }
    auto est = solver.Estimate(bearings);
    if (!est.ok()) continue;
    ++n;
    const geom::SE3d Te = geom::LiftToSE3(est->pose, 0.0) * mount;
    std::vector<errormodel::BearingObs> obs;
    for (std::size_t i = 0; i < bearings.size(); ++i)
      obs.push_back({(*map)[static_cast<std::size_t>(bearings[i].map_index)].centre(),
                     Te.rotation() * bearings[i].direction, eps[i]});
    errormodel::ErrorModelOptions eo;
    eo.fiducial_bound_m = 0;  // the simulated fiducials are where the plan put them
    const errormodel::RegionBound b =
        errormodel::BoundRegion(Te.translation().head<2>(), Te.translation().z(), obs, eo);
    const double err = (Te.translation() - T.translation()).head<2>().norm();
    within += b.bounded && err <= b.bound_m;
    meets += b.bounded && b.bound_m <= o.target_bound_m;
  }
  std::printf(
      "verification: %d random walkable poses, true error within the bound in %.1f %%, "
      "bound within the %.0f mm target in %.1f %%\n",
      n, 100.0 * within / n, o.target_bound_m * 1e3, 100.0 * meets / n);
  EXPECT_GE(within, n * 999 / 1000);
  EXPECT_GE(meets, n * 9 / 10);  // between grid viewpoints the bound may exceed the target
}

TEST(FiducialPlanning, OptionsAreValidatedByName) {
  PlannerOptions o;
  o.min_visible = 1;
  EXPECT_NE(o.Validate().message().find("min_visible"), std::string::npos);
  o = {};
  o.family = "tag25h9";
  EXPECT_NE(o.Validate().message().find("family"), std::string::npos);
}

}  // namespace
}  // namespace soi::planning
