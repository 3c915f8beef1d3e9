// Pose from bearings (closed form and refinement) and the live pose filter on a simulated drive.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "soi/cart/tracking/pose_filter.hpp"
#include "soi/common/fiducial/pose_from_bearings.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/cart_physics.hpp"
#include "tracking_synthetic.hpp"

namespace soi::cart::tracking {

// The fiducial geometry these tests drive with the pose filter.
using namespace ::soi::fiducial;  // NOLINT(google-build-using-namespace)
namespace {

using fiducial::testing::NoisyBearings;
using fiducial::testing::PoseError;
using fiducial::testing::TrueBearing;

FiducialMap OfficeMap() {
  auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
  EXPECT_TRUE(s.ok());
  auto m = FiducialMap::FromScene(*s);
  EXPECT_TRUE(m.ok());
  return *m;
}

const geom::SE3d kMount = geom::SE3d::Translation({0.12, -0.04, 1.6});

TEST(TrackingPoseFromBearings, PairClosedFormIsExactOnNoiselessBearings) {
  const FiducialMap map = OfficeMap();
  const geom::SE2d truth{2.1, 1.4, 0.4};
  for (int a = 0; a < 6; ++a) {
    for (int b = a + 1; b < 6; ++b) {
      auto p = PoseFromBearingPair(map, kMount, TrueBearing(map, a, truth, kMount),
                                   TrueBearing(map, b, truth, kMount));
      ASSERT_TRUE(p.ok()) << p.status().ToString();
      EXPECT_LT(PoseError(*p, truth).norm(), 1e-9) << "pair " << a << ", " << b;
    }
  }
}

TEST(TrackingPoseFromBearings, RefinementIsExactNoiselessAndUnbiasedUnderNoise) {
  const FiducialMap map = OfficeMap();
  const geom::SE2d truth{1.3, 2.0, -2.5};
  std::vector<int> all{0, 1, 2, 3, 4, 5};
  std::mt19937_64 rng(5);
  PoseFromBearings solver(map, kMount);
  auto exact = solver.Estimate(NoisyBearings(map, all, truth, kMount, 0.0 + 1e-12, rng));
  ASSERT_TRUE(exact.ok()) << exact.status().ToString();
  EXPECT_LT(PoseError(exact->pose, truth).norm(), 1e-9);
  // 400 trials at 2 mrad: the mean error is within 4 standard errors of zero and the
  // normalised error squared (NEES) averages about 3.
  constexpr int kTrials = 400;
  const double sigma = 2e-3;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  double nees = 0;
  for (int t = 0; t < kTrials; ++t) {
    auto est = solver.Estimate(NoisyBearings(map, all, truth, kMount, sigma, rng));
    ASSERT_TRUE(est.ok()) << est.status().ToString();
    const Eigen::Vector3d e = PoseError(est->pose, truth);
    sum += e;
    sum2 += e.cwiseProduct(e);
    nees += e.dot(est->covariance.ldlt().solve(e));
  }
  const Eigen::Vector3d mean = sum / kTrials;
  const Eigen::Vector3d sd = (sum2 / kTrials - mean.cwiseProduct(mean)).cwiseSqrt();
  nees /= kTrials;
  std::printf("noise 2 mrad: sd x %.2f mm, y %.2f mm, heading %.3f deg; mean NEES %.2f\n",
              sd.x() * 1e3, sd.y() * 1e3, sd.z() * 180 / M_PI, nees);
  for (int k = 0; k < 3; ++k) EXPECT_LT(std::abs(mean[k]), 4 * sd[k] / std::sqrt(kTrials));
  // chi-square with 3 x 400 dof: 99 % interval of the mean is about [2.70, 3.32]; the
  // covariance is only ever inflated (by the reduced chi-square), so allow below.
  EXPECT_GT(nees, 1.5);
  EXPECT_LT(nees, 3.35);
}

TEST(TrackingPoseFromBearings, AWrongBearingIsRejectedAsAnOutlier) {
  const FiducialMap map = OfficeMap();
  const geom::SE2d truth{2.5, 1.0, 1.0};
  std::mt19937_64 rng(9);
  auto b = NoisyBearings(map, {0, 1, 2, 3, 4, 5}, truth, kMount, 1e-3, rng);
  b[2].direction = TrueBearing(map, 4, truth, kMount).direction;  // tag 4's ray labelled 2
  PoseFromBearings solver(map, kMount);
  auto est = solver.Estimate(b);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  EXPECT_EQ(est->outliers, 1);
  EXPECT_EQ(est->inliers, 5);
  EXPECT_LT(PoseError(est->pose, truth).head<2>().norm(), 0.01);
}

// A drive in circles through the office: CartPhysics gives the truth and the wheel rotations
// (with slip and encoder noise); bearings from the true camera pose plus noise at 10 Hz.
struct DriveResult {
  double rms_pos = 0, rms_heading = 0, mean_nees = 0, within95 = 0;
  int frames = 0;
};

DriveResult Drive(const FiducialMap& map, PoseFilter& filter, double seconds, bool bearings,
                  std::vector<double>* det = nullptr, std::uint32_t* flags = nullptr) {
  sim::CartGeometry geo;
  sim::CartPhysics cart(geo, {}, filter.pose(), 17);
  sim::SlipModel slip;
  slip.mean = 0.005;
  slip.stddev = 0.01;
  slip.encoder_noise_rad = 0.002;
  cart.SetSlip(slip);
  std::mt19937_64 rng(23);
  const double dt = 0.02, v = 0.3, w = 0.3, r = geo.wheel_diameter_m / 2;
  const double left = (v - w * geo.track_width_m / 2) / r,
               right = (v + w * geo.track_width_m / 2) / r;
  DriveResult out;
  double se_pos = 0, se_head = 0;
  const int steps = static_cast<int>(seconds / dt);
  for (int i = 1; i <= steps; ++i) {
    const sim::StepResult s = cart.Step(dt, left, right);
    EXPECT_TRUE(filter.PredictWheels(s.left_wheel_rad, s.right_wheel_rad).ok());
    if (i % 5 != 0) continue;
    std::vector<Bearing> b;
    if (bearings) b = NoisyBearings(map, {0, 1, 2, 3, 4, 5}, cart.pose(), kMount, 1.5e-3, rng);
    const FilterUpdateStats st = filter.Update(b);
    if (flags != nullptr) *flags = st.flags;
    const Eigen::Vector3d e = PoseError(filter.pose(), cart.pose());
    se_pos += e.head<2>().squaredNorm();
    se_head += e.z() * e.z();
    const double nees = e.dot(filter.covariance().ldlt().solve(e));
    out.mean_nees += nees;
    out.within95 += nees < 7.81 ? 1 : 0;
    if (det != nullptr) det->push_back(filter.covariance().determinant());
    ++out.frames;
  }
  out.rms_pos = std::sqrt(se_pos / out.frames);
  out.rms_heading = std::sqrt(se_head / out.frames);
  out.mean_nees /= out.frames;
  out.within95 /= out.frames;
  return out;
}

// The filter's odometry noise for the simulated wheels: encoder noise 0.002 rad per step on a
// 0.0825 m radius, slip N(0.005, 0.01) clamped at 0 per step: mean 0.007 (the travel scale the
// filter estimates, 0.993) and spread 0.0074 (white, per step).
PoseFilterOptions DriveOptions() {
  PoseFilterOptions opt;
  opt.T_cart_camera = kMount;
  opt.odometry.sigma_fraction = 0.0;
  opt.odometry.sigma_floor_m = 0.002 * 0.0825;
  opt.odometry.slip_sigma_fraction = 0.0074;
  return opt;
}

TEST(TrackingPoseFilter, SimulatedDriveIsAccurateAndConsistent) {
  const FiducialMap map = OfficeMap();
  const PoseFilterOptions opt = DriveOptions();
  PoseFilter filter(map, opt);
  ASSERT_TRUE(filter.Reset({2.0, 0.5, 0.0}, Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal()).ok());
  const DriveResult d = Drive(map, filter, 60.0, true);
  std::printf(
      "drive 60 s, %d frames: RMS %.2f mm, %.3f deg; mean NEES %.2f, %.0f %% under "
      "chi2(3, 95 %%)\n",
      d.frames, d.rms_pos * 1e3, d.rms_heading * 180 / M_PI, d.mean_nees, 100 * d.within95);
  std::printf("travel scale %.4f +- %.4f (truth: mean slip 0.007)\n", filter.travel_scale(),
              std::sqrt(filter.travel_scale_variance()));
  EXPECT_LT(d.rms_pos, 0.01);
  EXPECT_LT(d.rms_heading, 0.2 * M_PI / 180);
  // Consistency: the mean NEES of 3-dof errors is chi-square(3 N) / N. Frames 0.1 s apart are
  // correlated (the error decorrelates over about ten updates), so take N = 60 effective
  // samples: chi2(180) / 60 lies in [2.41, 3.66] with 95 % probability.
  EXPECT_GT(d.mean_nees, 2.41);
  EXPECT_LT(d.mean_nees, 3.66);
  EXPECT_GT(d.within95, 0.9);  // chi-square(3) 95 % bound: about 95 % of frames inside
  EXPECT_NEAR(filter.travel_scale(), 0.993, 3 * std::sqrt(filter.travel_scale_variance()));
}

// Without the travel-scale state, a mean slip is an error the white odometry noise cannot
// describe: the same drive leaves the filter overconfident (this is what the scale state fixes).
TEST(TrackingPoseFilter, AFixedTravelScaleIsOverconfidentUnderMeanSlip) {
  const FiducialMap map = OfficeMap();
  PoseFilterOptions opt = DriveOptions();
  opt.odometry.travel_scale_sigma = 0;
  PoseFilter filter(map, opt);
  ASSERT_TRUE(filter.Reset({2.0, 0.5, 0.0}, Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal()).ok());
  const DriveResult d = Drive(map, filter, 60.0, true);
  std::printf("fixed travel scale: mean NEES %.2f, %.0f %% under chi2(3, 95 %%)\n", d.mean_nees,
              100 * d.within95);
  EXPECT_EQ(filter.travel_scale(), 1.0);
  EXPECT_GT(d.mean_nees, 3.66);
}

TEST(TrackingPoseFilter, OdometryOnlyGrowsTheCovarianceAndFlagsTheFrames) {
  const FiducialMap map = OfficeMap();
  const PoseFilterOptions opt = DriveOptions();
  PoseFilter filter(map, opt);
  ASSERT_TRUE(filter.Reset({2.0, 0.5, 0.0}, Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal()).ok());
  std::vector<double> dets;
  std::uint32_t flags = 0;
  const DriveResult d = Drive(map, filter, 20.0, false, &dets, &flags);
  EXPECT_EQ(flags, dataset::kFlagOdometryOnly | dataset::kFlagFewFiducials);
  // det(F P F^T + Q) >= det(P) since det F = 1: the uncertainty volume never shrinks (the trace
  // may, when a circle brings heading error back into position).
  for (std::size_t i = 1; i < dets.size(); ++i) EXPECT_GE(dets[i], dets[i - 1]);
  EXPECT_GT(dets.back(), 10 * dets.front());
  std::printf("odometry only 20 s: RMS %.1f mm, covariance det %.2e -> %.2e, mean NEES %.2f\n",
              d.rms_pos * 1e3, dets.front(), dets.back(), d.mean_nees);
  EXPECT_LT(d.mean_nees, 8.0);  // drift stays inside what the covariance admits
  // One fiducial: few fiducials, not odometry only.
  std::mt19937_64 rng(1);
  const FilterUpdateStats one =
      filter.Update(NoisyBearings(map, {2}, filter.pose(), kMount, 1e-3, rng));
  EXPECT_EQ(one.flags, dataset::kFlagFewFiducials);
  dataset::FrameRecord rec;
  filter.FillRecord(one, &rec);
  EXPECT_EQ(rec.flags, dataset::kFlagFewFiducials);
  Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> C(rec.covariance.data());
  EXPECT_LT((C - C.transpose()).norm(), 1e-12);
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(C);
  EXPECT_EQ(llt.info(), Eigen::Success);
  EXPECT_NEAR(rec.position[2], 1.6, 1e-12);
}

}  // namespace
}  // namespace soi::cart::tracking

namespace soi::cart::tracking {
namespace {

// The office's tags as a survey with one blunder (tag 2, on the east wall, misread by 15 cm
// along its wall), and the bearings from a true pose to the tags' true corners.
struct OfficeBlunder {
  OfficeBlunder() {
    auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/office.yaml");
    EXPECT_TRUE(s.ok());
    std::vector<scene::Fiducial> surveyed = s->fiducials;
    surveyed[2].pose = geom::SE3d(surveyed[2].pose.rotation(),
                                  surveyed[2].pose.translation() + geom::Vec3d(0, 0.15, 0));
    truth_map = std::move(fiducial::FiducialMap::FromScene(*s)).value();
    survey = std::move(fiducial::FiducialMap::FromFiducials(surveyed)).value();
  }
  std::vector<fiducial::Bearing> Seen(std::initializer_list<int> tags) const {
    const geom::SE3d T_wc = geom::LiftToSE3(truth, 0.0) * kMount;
    std::vector<fiducial::Bearing> b;
    for (int i : tags) {
      const fiducial::MappedFiducial& f = truth_map[static_cast<std::size_t>(i)];
      for (int k = 0; k < fiducial::kCornersPerTag; ++k)
        b.push_back({i, k, (T_wc.inverse() * f.Point(k)).normalized(), 2e-3});
    }
    return b;
  }
  fiducial::FiducialMap truth_map, survey;
  const geom::SE2d truth{2.0, 1.5, 0.3};
  // 10 cm and 3 degrees off, uncertain enough for the blunder to pass the gate.
  const geom::SE2d off{truth.x + 0.1, truth.y - 0.05, truth.theta + 0.05};
  const Eigen::Matrix3d vague = Eigen::Vector3d(0.04, 0.04, 0.01).asDiagonal();
  PoseFilterOptions Options() const {
    PoseFilterOptions o;
    o.T_cart_camera = kMount;
    return o;
  }
};

// A mis-surveyed tag among four, its four corners each a little off the same way, seen with a
// prior vague enough that every tag passes the gate: the other three contradict it after the
// fit, it is left out, and the pose stays near the truth.
TEST(TrackingPoseFilter, ATagTheOthersContradictIsLeftOut) {
  const OfficeBlunder w;
  const PoseFilterOptions o = w.Options();
  PoseFilter filter(w.survey, o);
  ASSERT_TRUE(filter.Reset(w.off, w.vague).ok());
  const FilterUpdateStats st = filter.Update(w.Seen({1, 2, 3, 5}));
  const double error = PoseError(filter.pose(), w.truth).head<2>().norm();
  std::printf("blunder: %d accepted, %d gated (%d contradicted), %d tags; error %.1f mm\n",
              st.accepted, st.gated, st.contradicted, st.tags, error * 1e3);
  EXPECT_EQ(st.contradicted, 4);
  EXPECT_EQ(st.tags, 3);
  EXPECT_LT(error, 0.005);
}

// The same blunder, contradicted in three frames, is given up: seen alone later with a prior
// vague enough to let it through the gate, it no longer pulls the pose (it pulled it by most of
// its 15 cm before); a good tag judged as often stays.
TEST(TrackingPoseFilter, ATagContradictedAgainAndAgainIsNotUsedAnyMore) {
  const OfficeBlunder w;
  const PoseFilterOptions o = w.Options();
  // Alone, with nothing to contradict it, the blunder pulls the pose.
  PoseFilter naive(w.survey, o);
  ASSERT_TRUE(naive.Reset(w.truth, w.vague).ok());
  naive.Update(w.Seen({2}));
  const double pulled = PoseError(naive.pose(), w.truth).head<2>().norm();

  PoseFilter filter(w.survey, o);
  for (int frame = 0; frame < 3; ++frame) {
    ASSERT_TRUE(filter.Reset(w.off, w.vague).ok());
    filter.Update(w.Seen({1, 2, 3, 5}));
  }
  ASSERT_EQ(filter.distrusted_tags(), std::vector<int>{2});
  ASSERT_TRUE(filter.Reset(w.truth, w.vague).ok());
  const FilterUpdateStats alone = filter.Update(w.Seen({2}));
  const double error = PoseError(filter.pose(), w.truth).head<2>().norm();
  std::printf(
      "blunder alone: pulled %.1f mm when trusted, %.1f mm once given up (%d bearings "
      "distrusted)\n",
      pulled * 1e3, error * 1e3, alone.distrusted);
  EXPECT_GT(pulled, 0.02);
  EXPECT_EQ(alone.distrusted, 4);
  EXPECT_EQ(alone.accepted, 0);
  EXPECT_LT(error, 1e-9);
  // The good tags stay in use.
  const FilterUpdateStats good = filter.Update(w.Seen({1, 3}));
  EXPECT_EQ(good.tags, 2);
  EXPECT_EQ(good.distrusted, 0);
}

}  // namespace
}  // namespace soi::cart::tracking
