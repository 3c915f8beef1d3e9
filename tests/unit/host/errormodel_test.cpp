// The per-image error bound (host/errormodel): conservative (the truth is inside the region,
// so the true error is within the bound) and tight (the bound is a small multiple of the true
// error) on bearings whose noise stays within its stated bound, with the cart's own estimator;
// and its behaviour on the weak and extreme cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/errormodel/error_model.hpp"

namespace soi::errormodel {
namespace {

using fiducial::Bearing;
using fiducial::FiducialMap;
using fiducial::PoseFromBearings;

const geom::SE3d kMount = geom::SE3d::Translation({0.12, -0.04, 1.6});

struct World {
  std::vector<scene::Fiducial> truth;   // where the fiducials are
  std::vector<scene::Fiducial> mapped;  // where the map says they are (within delta)
};

// Office fiducials, and a map of them displaced by up to `delta` in a random direction.
World OfficeWorld(double delta, std::mt19937_64& rng, Vec3d offset = Vec3d::Zero()) {
  auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  World w;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (scene::Fiducial f : s->fiducials) {
    f.pose = geom::SE3d(f.pose.rotation(), f.pose.translation() + offset);
    w.truth.push_back(f);
    Vec3d d;
    do d = Vec3d(u(rng), u(rng), u(rng));
    while (d.squaredNorm() > 1.0);
    f.pose = geom::SE3d(f.pose.rotation(), f.pose.translation() + delta * d);
    w.mapped.push_back(f);
  }
  return w;
}

// The true ray to fiducial i, turned by an angle uniform in [0, eps] about a random axis
// perpendicular to it: noise within its bound.
Vec3d NoisyRay(const Vec3d& true_dir, double eps, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Vec3d b = true_dir.normalized();
  const Vec3d a = std::abs(b.z()) < 0.9 ? Vec3d::UnitZ() : Vec3d::UnitX();
  const Vec3d e1 = b.cross(a).normalized(), e2 = b.cross(e1);
  const double phi = 2 * M_PI * u(rng), ang = eps * u(rng);
  const Vec3d axis = std::cos(phi) * e1 + std::sin(phi) * e2;
  return Eigen::AngleAxisd(ang, axis) * b;
}

struct Trial {
  double true_error = 0;
  RegionBound bound;
  bool truth_in_region = false;
};

// One image at cart pose `cart`: bearings to every fiducial within noise eps, the cart's
// estimator on the mapped positions, then the bound around the estimated camera centre.
std::optional<Trial> RunTrial(const World& w, const geom::SE2d& cart, double eps, double delta,
                              std::mt19937_64& rng) {
  auto map = FiducialMap::FromFiducials(w.mapped);
  EXPECT_TRUE(map.ok());
  const geom::SE3d T_wc = geom::LiftToSE3(cart, 0.0) * kMount;
  std::vector<Bearing> bearings;
  for (std::size_t i = 0; i < w.truth.size(); ++i) {
    Bearing b;
    b.map_index = static_cast<int>(i);
    b.direction = NoisyRay(T_wc.inverse() * w.truth[i].pose.translation(), eps, rng);
    b.sigma_rad = eps / 2;
    bearings.push_back(b);
  }
  PoseFromBearings solver(*map, kMount);
  auto est = solver.Estimate(bearings);
  if (!est.ok()) return std::nullopt;
  const geom::SE3d T_est = geom::LiftToSE3(est->pose, 0.0) * kMount;
  std::vector<BearingObs> obs;
  for (const Bearing& b : bearings)
    obs.push_back({w.mapped[static_cast<std::size_t>(b.map_index)].pose.translation(),
                   T_est.rotation() * b.direction, eps});
  ErrorModelOptions o;
  o.fiducial_bound_m = delta;
  Trial t;
  const Vec2d est_xy = T_est.translation().head<2>(), true_xy = T_wc.translation().head<2>();
  t.bound = BoundRegion(est_xy, T_est.translation().z(), obs, o);
  t.true_error = (est_xy - true_xy).norm();
  t.truth_in_region = InRegion(true_xy, T_wc.translation().z(), obs, delta);
  return t;
}

TEST(ErrorModel, ConservativeAndTightWithNoiseWithinItsBounds) {
  std::mt19937_64 rng(11);
  constexpr double kEps = 2e-3;    // 2 mrad: about a pixel of a 1024 px paraboloid
  constexpr double kDelta = 0.01;  // fiducials mapped within 1 cm
  std::uniform_real_distribution<double> ux(0.8, 5.2), uy(0.8, 3.2), ut(-M_PI, M_PI);
  std::vector<double> ratio;
  int within = 0, inside = 0, n = 0, unbounded = 0;
  for (int k = 0; k < 1000; ++k) {
    const World w = OfficeWorld(kDelta, rng);
    const auto t = RunTrial(w, geom::SE2d{ux(rng), uy(rng), ut(rng)}, kEps, kDelta, rng);
    if (!t) continue;
    ++n;
    if (!t->bound.bounded) {
      ++unbounded;
      continue;
    }
    within += t->true_error <= t->bound.bound_m;
    inside += t->truth_in_region;
    ratio.push_back(t->bound.bound_m / std::max(t->true_error, 1e-6));
  }
  ASSERT_GT(n, 900);
  std::sort(ratio.begin(), ratio.end());
  const double median = ratio[ratio.size() / 2];
  std::printf(
      "error model: %d images, %d unbounded, true error within the bound in %.2f %%, "
      "truth in the region in %.2f %%, median bound / true error %.2f\n",
      n, unbounded, 100.0 * within / (n - unbounded), 100.0 * inside / (n - unbounded), median);
  EXPECT_EQ(unbounded, 0);
  EXPECT_GE(static_cast<double>(within) / (n - unbounded), 0.999);
  EXPECT_GE(static_cast<double>(inside) / (n - unbounded), 0.999);
  EXPECT_LE(median, 4.0);
}

TEST(ErrorModel, TheBoundGrowsWithTheNoiseBound) {
  std::mt19937_64 rng(3);
  const World w = OfficeWorld(0.0, rng);
  double last = 0;
  for (double eps : {0.5e-3, 1e-3, 2e-3, 4e-3}) {
    std::mt19937_64 r2(8);
    const auto t = RunTrial(w, geom::SE2d{2.0, 1.5, 0.3}, eps, 0.0, r2);
    ASSERT_TRUE(t && t->bound.bounded);
    EXPECT_GT(t->bound.bound_m, last) << eps;
    last = t->bound.bound_m;
  }
}

TEST(ErrorModelStability, WeakAndExtremeCases) {
  const double z = 1.6;
  const Vec3d f1(3, 0, 2.0), f2(0, 3, 2.2), f3(-3, 0.1, 1.9);
  auto dir = [&](const Vec3d& f, const Vec2d& p) {
    return (f - Vec3d(p.x(), p.y(), z)).normalized();
  };
  const Vec2d p(0.2, 0.1);
  ErrorModelOptions o;
  o.fiducial_bound_m = 0.0;
  // One fiducial: a ring of positions, no bound.
  {
    const std::vector<BearingObs> one = {{f1, dir(f1, p), 1e-3}};
    const RegionBound b = BoundRegion(p, z, one, o);
    EXPECT_FALSE(b.bounded);
    EXPECT_TRUE(std::isinf(b.bound_m));
  }
  // Two fiducials: elevations and their subtended azimuth still close the region.
  {
    const std::vector<BearingObs> two = {{f1, dir(f1, p), 1e-3}, {f2, dir(f2, p), 1e-3}};
    const RegionBound b = BoundRegion(p, z, two, o);
    EXPECT_TRUE(b.bounded);
    EXPECT_TRUE(std::isfinite(b.bound_m));
    EXPECT_TRUE(b.estimate_in_region);
  }
  // Nearly collinear (f1 and f3 on either side, 178 degrees apart) with f2: still bounded.
  {
    const std::vector<BearingObs> obs = {
        {f1, dir(f1, p), 1e-3}, {f3, dir(f3, p), 1e-3}, {f2, dir(f2, p), 1e-3}};
    const RegionBound b = BoundRegion(p, z, obs, o);
    EXPECT_TRUE(b.bounded);
  }
  // The camera next to a fiducial (10 cm away, 5 cm above): finite, no NaN.
  {
    const Vec3d near(p.x() + 0.1, p.y(), z + 0.05);
    const std::vector<BearingObs> obs = {
        {near, dir(near, p), 1e-3}, {f1, dir(f1, p), 1e-3}, {f2, dir(f2, p), 1e-3}};
    const RegionBound b = BoundRegion(p, z, obs, o);
    EXPECT_TRUE(b.bounded);
    EXPECT_FALSE(std::isnan(b.bound_m));
  }
  // 10 km from the origin: the same bound as at the origin.
  {
    const Vec3d off(1e4, -1e4, 0);
    const Vec2d po = p + off.head<2>();
    const std::vector<BearingObs> a = {
        {f1, dir(f1, p), 1e-3}, {f2, dir(f2, p), 1e-3}, {f3, dir(f3, p), 1e-3}};
    const std::vector<BearingObs> b = {
        {f1 + off, dir(f1, p), 1e-3}, {f2 + off, dir(f2, p), 1e-3}, {f3 + off, dir(f3, p), 1e-3}};
    const RegionBound ra = BoundRegion(p, z, a, o), rb = BoundRegion(po, z, b, o);
    ASSERT_TRUE(ra.bounded && rb.bounded);
    EXPECT_NEAR(ra.bound_m, rb.bound_m, 2 * o.resolution_m);
  }
  // NaN and infinite observations are left out and counted out.
  {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::vector<BearingObs> obs = {{f1, dir(f1, p), 1e-3},
                                         {f2, dir(f2, p), 1e-3},
                                         {f3, Vec3d(nan, 0, 0), 1e-3},
                                         {Vec3d(INFINITY, 0, 0), dir(f3, p), 1e-3}};
    const RegionBound b = BoundRegion(p, z, obs, o);
    EXPECT_EQ(b.fiducials, 2);
    EXPECT_TRUE(b.bounded);
  }
  // Bad options are refused by name.
  ErrorModelOptions bad;
  bad.directions = 3;
  EXPECT_NE(bad.Validate().message().find("directions"), std::string::npos);
}

TEST(ErrorModel, AngularBoundFollowsTheCameraResolution) {
  auto cam = camera::CreateCameraModel(
      {"paraboloid", 1, 1024, 1024, {{"focal_radius", 512}, {"cx", 511.5}, {"cy", 511.5}}});
  ASSERT_TRUE(cam.ok());
  const double inner = AngularBound(**cam, {611.5, 511.5}, 1.0);
  const double outer = AngularBound(**cam, {961.5, 511.5}, 1.0);
  EXPECT_GT(inner, 0);
  EXPECT_GT(outer, 0);
  EXPECT_NE(inner, outer);
  EXPECT_NEAR(AngularBound(**cam, {611.5, 511.5}, 2.0), 2 * inner, 0.05 * inner);
}

}  // namespace
}  // namespace soi::errormodel
