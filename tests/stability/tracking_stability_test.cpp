// Pose from bearings and the live filter on extreme geometry: two fiducials, nearly collinear
// fiducials, the camera next to a fiducial, coordinates 10 km from the origin, non-finite input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "soi/cart/tracking/pose_filter.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "tracking_synthetic.hpp"

namespace soi::cart::tracking {

// The fiducial geometry these tests drive with the pose filter.
using namespace ::soi::fiducial;  // NOLINT(google-build-using-namespace)
namespace {

using fiducial::testing::NoisyBearings;
using fiducial::testing::PoseError;
using fiducial::testing::TrueBearing;

const geom::SE3d kMount = geom::SE3d::Translation({0.0, 0.0, 1.6});

scene::Fiducial Tag(int id, const geom::Vec3d& at, const geom::Vec3d& normal) {
  scene::Fiducial f;
  f.id = id;
  const geom::Vec3d z = normal.normalized();
  const geom::Vec3d y = (geom::Vec3d::UnitZ() - z.z() * z).normalized();
  geom::Mat3d R;
  R.col(0) = y.cross(z);
  R.col(1) = y;
  R.col(2) = z;
  f.pose = geom::SE3d(R, at);
  f.size = 0.2;
  return f;
}

FiducialMap Map(const std::vector<scene::Fiducial>& f) {
  auto m = FiducialMap::FromFiducials(f);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return *m;
}

// Mean NEES of the estimator over the noisy trials that gave a fix; the others must fail with
// the weak-geometry error (counted in *refused).
double MeanNees(const FiducialMap& map, const std::vector<int>& idx, const geom::SE2d& truth,
                double sigma, int trials, double* max_sd_m, int* refused = nullptr) {
  PoseFromBearings solver(map, kMount);
  std::mt19937_64 rng(3);
  double nees = 0, se = 0;
  int fixes = 0;
  if (refused != nullptr) *refused = 0;
  for (int t = 0; t < trials; ++t) {
    auto est = solver.Estimate(NoisyBearings(map, idx, truth, kMount, sigma, rng));
    if (!est.ok()) {
      EXPECT_NE(est.status().message().find("weak geometry"), std::string::npos)
          << est.status().message();
      EXPECT_NE(refused, nullptr) << est.status().message();
      if (refused != nullptr) ++*refused;
      continue;
    }
    ++fixes;
    EXPECT_TRUE(est->covariance.allFinite());
    const Eigen::Vector3d e = PoseError(est->pose, truth);
    nees += e.dot(est->covariance.ldlt().solve(e));
    se += e.head<2>().squaredNorm();
  }
  *max_sd_m = std::sqrt(se / std::max(1, fixes));
  return fixes > 0 ? nees / fixes : 0.0;
}

TEST(TrackingStability, OnlyTwoFiducialsGiveAFixWithAnHonestCovariance) {
  const FiducialMap map = Map({Tag(0, {3, 0, 0.9}, {0, 1, 0}), Tag(1, {0, 2.5, 1.1}, {1, 0, 0})});
  const geom::SE2d truth{1.5, 1.2, 0.7};
  PoseFromBearings solver(map, kMount);
  auto exact = solver.Estimate(
      std::vector<Bearing>{TrueBearing(map, 0, truth, kMount), TrueBearing(map, 1, truth, kMount)});
  ASSERT_TRUE(exact.ok()) << exact.status().ToString();
  EXPECT_LT(PoseError(exact->pose, truth).norm(), 1e-9);
  double rms = 0;
  const double nees = MeanNees(map, {0, 1}, truth, 2e-3, 300, &rms);
  std::printf("two fiducials: RMS %.1f mm, mean NEES %.2f\n", rms * 1e3, nees);
  EXPECT_GT(nees, 0.5);
  EXPECT_LT(nees, 3.6);
}

TEST(TrackingStability, NearlyCollinearFiducialsAreFiniteAndHonest) {
  // Seen from (0, 0) the two tags subtend 1.7 degrees.
  const FiducialMap map =
      Map({Tag(0, {5.0, 0.0, 0.9}, {-1, 0, 0}), Tag(1, {5.1, 0.15, 1.2}, {-1, 0, 0})});
  const geom::SE2d truth{0, 0, 0.2};
  const geom::Vec3d a = map[0].centre(), b = map[1].centre();
  const double subtended = std::acos(a.head<2>().normalized().dot(b.head<2>().normalized()));
  ASSERT_LT(subtended, 2 * M_PI / 180);
  // Two tags only: the fix is refused as weak geometry, or given with an honest covariance.
  double rms = 0;
  int refused = 0;
  const double nees = MeanNees(map, {0, 1}, truth, 1e-3, 300, &rms, &refused);
  std::printf("collinear (%.2f deg), 2 tags: %d of 300 refused; fixes RMS %.1f mm, NEES %.2f\n",
              subtended * 180 / M_PI, refused, rms * 1e3, nees);
  if (refused < 300) {
    EXPECT_LT(nees, 4.0);
  }
  // With a third tag well off the line the fix is good and honest.
  const FiducialMap three =
      Map({Tag(0, {5.0, 0.0, 0.9}, {-1, 0, 0}), Tag(1, {5.1, 0.15, 1.2}, {-1, 0, 0}),
           Tag(2, {0, 3, 1.0}, {0, -1, 0})});
  const double nees3 = MeanNees(three, {0, 1, 2}, truth, 1e-3, 300, &rms, &refused);
  std::printf("collinear pair plus one: %d refused, RMS %.1f mm, NEES %.2f\n", refused, rms * 1e3,
              nees3);
  EXPECT_EQ(refused, 0);
  EXPECT_GT(nees3, 0.5);
  EXPECT_LT(nees3, 3.6);
}

TEST(TrackingStability, CameraNextToAFiducial) {
  // Camera 3 cm from a tag's floor position: its ray is nearly straight down the axis.
  const FiducialMap map = Map({Tag(0, {1.0, 0.0, 0.9}, {0, 1, 0}), Tag(1, {3, 0, 1.0}, {0, 1, 0}),
                               Tag(2, {0, 2, 1.1}, {1, 0, 0})});
  const geom::SE2d truth{1.0, 0.03, 2.0};
  PoseFromBearings solver(map, kMount);
  auto exact = solver.Estimate(std::vector<Bearing>{TrueBearing(map, 0, truth, kMount),
                                                    TrueBearing(map, 1, truth, kMount),
                                                    TrueBearing(map, 2, truth, kMount)});
  ASSERT_TRUE(exact.ok()) << exact.status().ToString();
  EXPECT_LT(PoseError(exact->pose, truth).norm(), 1e-8);
  double rms = 0;
  const double nees = MeanNees(map, {0, 1, 2}, truth, 2e-3, 300, &rms);
  std::printf("next to a fiducial: RMS %.2f mm, mean NEES %.2f\n", rms * 1e3, nees);
  EXPECT_GT(nees, 0.5);
  EXPECT_LT(nees, 3.6);
  // The filter's update straight down the axis stays finite.
  PoseFilter filter(map, {});
  ASSERT_TRUE(filter.Reset(truth, Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal()).ok());
  std::mt19937_64 rng(8);
  const FilterUpdateStats st =
      filter.Update(NoisyBearings(map, {0, 1, 2}, truth, kMount, 2e-3, rng));
  EXPECT_EQ(st.accepted, 3);
  EXPECT_TRUE(filter.covariance().allFinite());
  EXPECT_LT(PoseError(filter.pose(), truth).head<2>().norm(), 0.02);
}

TEST(TrackingStability, TenKilometresFromTheOrigin) {
  const geom::Vec3d off(1e4, -1e4, 0);
  const FiducialMap map = Map({Tag(0, off + geom::Vec3d(1, 0, 0.9), {0, 1, 0}),
                               Tag(1, off + geom::Vec3d(3, 0, 1.1), {0, 1, 0}),
                               Tag(2, off + geom::Vec3d(4, 1.5, 0.8), {-1, 0, 0}),
                               Tag(3, off + geom::Vec3d(0, 1.5, 0.7), {1, 0, 0})});
  const geom::SE2d truth{off.x() + 2.1, off.y() + 1.4, -0.4};
  PoseFromBearings solver(map, kMount);
  std::vector<Bearing> b;
  b.reserve(4);
  for (int i = 0; i < 4; ++i) b.push_back(TrueBearing(map, i, truth, kMount));
  auto est = solver.Estimate(b);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  const Eigen::Vector3d e = PoseError(est->pose, truth);
  std::printf("10 km: error %.2e m, %.2e rad\n", e.head<2>().norm(), std::abs(e.z()));
  EXPECT_LT(e.head<2>().norm(), 1e-7);
  double rms = 0;
  const double nees = MeanNees(map, {0, 1, 2, 3}, truth, 2e-3, 200, &rms);
  EXPECT_GT(nees, 0.5);
  EXPECT_LT(nees, 3.6);
  PoseFilter filter(map, {});
  ASSERT_TRUE(filter
                  .Reset({truth.x + 0.02, truth.y - 0.01, truth.theta + 0.01},
                         Eigen::Vector3d(4e-4, 4e-4, 4e-4).asDiagonal())
                  .ok());
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(filter.PredictWheels(0, 0).ok());
    EXPECT_EQ(filter.Update(b).accepted, 4);
  }
  EXPECT_LT(PoseError(filter.pose(), truth).head<2>().norm(), 1e-4);
}

TEST(TrackingStability, NonFiniteBearingsAreRejectedAndCounted) {
  const FiducialMap map = Map({Tag(0, {1, 0, 0.9}, {0, 1, 0}), Tag(1, {3, 0, 1.1}, {0, 1, 0}),
                               Tag(2, {4, 1.5, 0.8}, {-1, 0, 0})});
  const geom::SE2d truth{2, 1.5, 0.1};
  std::vector<Bearing> b;
  b.reserve(3);
  for (int i = 0; i < 3; ++i) b.push_back(TrueBearing(map, i, truth, kMount));
  Bearing nan = b[0];
  nan.direction.x() = std::nan("");
  Bearing inf = b[1];
  inf.direction.z() = INFINITY;
  Bearing zero = b[2];
  zero.direction.setZero();
  Bearing bad_sigma = b[2];
  bad_sigma.sigma_rad = std::nan("");
  b.insert(b.end(), {nan, inf, zero, bad_sigma});
  PoseFromBearings solver(map, kMount);
  auto est = solver.Estimate(b);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  EXPECT_EQ(est->non_finite, 4);
  EXPECT_EQ(est->inliers, 3);
  EXPECT_LT(PoseError(est->pose, truth).norm(), 1e-9);
  PoseFilter filter(map, {});
  ASSERT_TRUE(filter.Reset(truth, Eigen::Matrix3d::Identity() * 1e-4).ok());
  const FilterUpdateStats st = filter.Update(b);
  EXPECT_EQ(st.non_finite, 4);
  EXPECT_EQ(st.accepted, 3);
  EXPECT_TRUE(filter.covariance().allFinite());
  // Only non-finite bearings: a clear error, not a pose.
  auto none = solver.Estimate(std::vector<Bearing>{nan, inf});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("0 usable"), std::string::npos) << none.status().message();
  EXPECT_FALSE(filter.PredictWheels(NAN, 0).ok());
  EXPECT_FALSE(filter.Reset({NAN, 0, 0}, Eigen::Matrix3d::Identity()).ok());
  EXPECT_FALSE(filter.Reset(truth, -Eigen::Matrix3d::Identity()).ok());
}

TEST(TrackingStability, FiducialAtCameraHeightGivesAClearPairError) {
  const FiducialMap map = Map({Tag(0, {1, 0, 1.6}, {0, 1, 0}), Tag(1, {3, 0, 1.1}, {0, 1, 0})});
  const geom::SE2d truth{2, 1.5, 0.1};
  auto p = PoseFromBearingPair(map, kMount, TrueBearing(map, 0, truth, kMount),
                               TrueBearing(map, 1, truth, kMount));
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("no range from elevation"), std::string::npos);
}

}  // namespace
}  // namespace soi::cart::tracking
