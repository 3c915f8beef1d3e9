// Stability of bundle adjustment and intrinsic calibration on hard geometry (issue item 7): only
// two fiducials, nearly collinear fiducials, the camera next to a fiducial, coordinates 10 km
// from the origin, a fiducial seen in a single frame, non-finite detections, no fiducial at
// all. Each must give a finite result with an honest covariance, or a clear error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "calibration_synthetic.hpp"
#include "soi/host/calibration/bundle.hpp"
#include "soi/host/calibration/intrinsics.hpp"

namespace soi::calib {
namespace {

scene::Fiducial WallTag(int id, const Vec3d& position, const Vec3d& normal, double size = 0.2) {
  scene::Fiducial f;
  f.id = id;
  f.size = size;
  f.pose = TagPoseFromNormal(position, normal);
  return f;
}

SE3d CameraAt(double x, double y, double yaw) {
  return geom::LiftToSE3(SE2d{x, y, yaw}, 1.6);
}

testing::SyntheticOptions Options() {
  testing::SyntheticOptions o;
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.pixel_sigma = 0.5;
  o.prior_error_max_m = 0.05;
  o.min_footprint_px = 3;
  o.max_range_m = 12;
  o.seed = 3;
  return o;
}

bool Finite(const BundleResult& r) {
  for (const SE3d& T : r.poses) {
    if (!T.translation().allFinite() || !T.rotation().coeffs().allFinite()) return false;
  }
  for (const SE3d& T : r.fiducials) {
    if (!T.translation().allFinite() || !T.rotation().coeffs().allFinite()) return false;
  }
  return std::isfinite(r.summary.final_cost) && std::isfinite(r.summary.rms_px);
}

// Honest: the true position error of each covariance frame is within k sigma (Mahalanobis
// distance of the 3-D position error) for all but `slack` frames.
void ExpectHonest(const BundleResult& r, const std::vector<SE3d>& truth, double k, int slack) {
  ASSERT_TRUE(r.summary.covariance_ok) << r.summary.covariance_message;
  int outside = 0;
  for (const PoseCovariance& c : r.summary.covariances) {
    const Eigen::Matrix3d p = c.covariance.topLeftCorner<3, 3>();
    const Vec3d e = r.poses[static_cast<size_t>(c.frame)].translation() -
                    truth[static_cast<size_t>(c.frame)].translation();
    const double m = std::sqrt(e.dot(p.ldlt().solve(e)));
    ASSERT_TRUE(std::isfinite(m));
    if (m > k) ++outside;
  }
  EXPECT_LE(outside, slack) << "of " << r.summary.covariances.size();
}

double MeanPositionSigma(const BundleResult& r) {
  double s = 0;
  for (const PoseCovariance& c : r.summary.covariances) {
    s += std::sqrt(c.covariance.topLeftCorner<3, 3>().trace());
  }
  return r.summary.covariances.empty() ? 0 : s / static_cast<double>(r.summary.covariances.size());
}

TEST(CalibrationStability, OnlyTwoFiducialsVisible) {
  const std::vector<scene::Fiducial> tags = {WallTag(0, {0, 0, 1.0}, {0, 1, 0}),
                                             WallTag(1, {1.5, 0, 1.1}, {0, 1, 0})};
  std::vector<SE3d> poses;
  poses.reserve(30);
  for (int i = 0; i < 30; ++i) poses.push_back(CameraAt(0.2 + 0.04 * i, 1.5 + 0.03 * i, 0.01 * i));
  const testing::SyntheticData d = testing::MakeSyntheticFromPoses(poses, tags, Options());
  for (int n : d.problem.ObservationsPerFrame()) ASSERT_EQ(n, 8);  // both tags, every frame
  BundleOptions o;
  o.covariance_frames = -1;
  const BundleResult r = BundleAdjust(d.problem, o);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  EXPECT_TRUE(Finite(r));
  const testing::Errors e =
      testing::Compare(r.poses, r.fiducials, d.true_poses, d.true_tags, false);
  std::printf("two fiducials: pose %.1f mm, sigma %.1f mm\n", e.position_rms_m * 1e3,
              MeanPositionSigma(r) * 1e3);
  EXPECT_LT(e.position_rms_m, 0.05);
  ExpectHonest(r, d.true_poses, 4.0, 2);
}

TEST(CalibrationStability, NearlyCollinearFiducialsGiveLargeButHonestCovariance) {
  // Two tags 10 cm apart seen from 5-6 m: they subtend about 1 degree.
  const std::vector<scene::Fiducial> tags = {WallTag(0, {0, 0, 1.0}, {0, 1, 0}, 0.08),
                                             WallTag(1, {0.1, 0, 1.0}, {0, 1, 0}, 0.08)};
  std::vector<SE3d> poses;
  poses.reserve(20);
  for (int i = 0; i < 20; ++i) poses.push_back(CameraAt(0.05 + 0.02 * i, 5.0 + 0.05 * i, 0.3));
  testing::SyntheticOptions so = Options();
  so.min_footprint_px = 1;
  const testing::SyntheticData d = testing::MakeSyntheticFromPoses(poses, tags, so);
  const Vec3d a = d.true_tags[0].translation() - poses[0].translation();
  const Vec3d b = d.true_tags[1].translation() - poses[0].translation();
  ASSERT_LT(std::acos(a.normalized().dot(b.normalized())) * 180 / M_PI, 2.0);
  ASSERT_GT(d.problem.observations.size(), 100u);
  BundleOptions o;
  o.covariance_frames = -1;
  const BundleResult r = BundleAdjust(d.problem, o);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  EXPECT_TRUE(Finite(r));
  // Honest: whatever the error is, the covariance covers it.
  ExpectHonest(r, d.true_poses, 4.0, 1);
  // And it is large compared with the wide geometry of two tags 1.5 m apart.
  const std::vector<scene::Fiducial> wide = {WallTag(0, {0, 0, 1.0}, {0, 1, 0}, 0.08),
                                             WallTag(1, {1.5, 0, 1.0}, {0, 1, 0}, 0.08)};
  std::vector<SE3d> near_poses;
  near_poses.reserve(20);
  for (int i = 0; i < 20; ++i) near_poses.push_back(CameraAt(0.7 + 0.02 * i, 2.0 + 0.05 * i, 0.3));
  const testing::SyntheticData dw = testing::MakeSyntheticFromPoses(near_poses, wide, so);
  const BundleResult rw = BundleAdjust(dw.problem, o);
  ASSERT_TRUE(rw.summary.covariance_ok);
  std::printf("collinear: sigma %.1f mm; wide: sigma %.1f mm\n", MeanPositionSigma(r) * 1e3,
              MeanPositionSigma(rw) * 1e3);
  EXPECT_GT(MeanPositionSigma(r), 3 * MeanPositionSigma(rw));
}

TEST(CalibrationStability, CameraNextToAFiducial) {
  const std::vector<scene::Fiducial> tags = {WallTag(0, {0, 0, 1.2}, {0, 1, 0}),
                                             WallTag(1, {2.0, 0, 1.0}, {0, 1, 0}),
                                             WallTag(2, {-2.0, 0, 0.9}, {0, 1, 0})};
  std::vector<SE3d> poses;
  poses.reserve(25);
  // From 2 m away up to 0.25 m in front of tag 0 (it then fills a large part of the image).
  for (int i = 0; i < 25; ++i) poses.push_back(CameraAt(0.02 * i, 2.0 - 0.07 * i, 1.0 + 0.02 * i));
  const testing::SyntheticData d = testing::MakeSyntheticFromPoses(poses, tags, Options());
  const std::vector<int> per_frame = d.problem.ObservationsPerFrame();
  ASSERT_GE(per_frame.back(), 4);  // the last frame still sees the near tag
  BundleOptions o;
  o.covariance_frames = -1;
  const BundleResult r = BundleAdjust(d.problem, o);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  EXPECT_TRUE(Finite(r));
  const testing::Errors e =
      testing::Compare(r.poses, r.fiducials, d.true_poses, d.true_tags, false);
  EXPECT_LT(e.position_rms_m, 0.03);
  EXPECT_LT(r.summary.rms_px, 0.8);
  ExpectHonest(r, d.true_poses, 4.0, 2);
}

testing::SyntheticData Office(int frames, int non_finite = 0) {
  testing::SyntheticOptions o = Options();
  o.scene_file = std::string(SOI_SCENES_DIR) + "/office.yaml";
  o.frames = frames;
  o.step_m = 0.15;
  o.line_spacing_m = 0.5;
  o.prior_error_max_m = 0.10;
  o.min_footprint_px = 6;
  o.max_range_m = 8;
  o.non_finite_detections = non_finite;
  auto d = testing::MakeSynthetic(o);
  EXPECT_TRUE(d.ok()) << d.status().ToString();
  return std::move(d).value();
}

// The same run 10 km from the origin (poses, tags, priors and odometry moved alike).
testing::SyntheticData TenKilometresOut(const testing::SyntheticData& d) {
  testing::SyntheticData far = d;
  const SE3d shift = SE3d::Translation(Vec3d(1e4, -1e4, 0));
  for (SE3d& T : far.true_poses) T = shift * T;
  for (SE3d& T : far.true_tags) T = shift * T;
  for (Frame& f : far.problem.frames) {
    f.T_world_camera = shift * f.T_world_camera;
    f.odometry.x += 1e4;
    f.odometry.y -= 1e4;
  }
  for (FiducialPrior& f : far.problem.fiducials) f.T_world_tag = shift * f.T_world_tag;
  return far;
}

TEST(CalibrationStability, CoordinatesTenKilometresFromTheOrigin) {
  const testing::SyntheticData d = Office(100);
  const testing::SyntheticData far = TenKilometresOut(d);
  BundleOptions o;
  const BundleResult r0 = BundleAdjust(d.problem, o);
  const BundleResult r1 = BundleAdjust(far.problem, o);
  ASSERT_TRUE(r1.summary.usable) << r1.summary.message;
  EXPECT_TRUE(Finite(r1));
  const testing::Errors e0 =
      testing::Compare(r0.poses, r0.fiducials, d.true_poses, d.true_tags, false);
  const testing::Errors e1 =
      testing::Compare(r1.poses, r1.fiducials, far.true_poses, far.true_tags, false);
  std::printf("origin: pose %.3f mm fid %.3f mm; 10 km: pose %.3f mm fid %.3f mm\n",
              e0.position_rms_m * 1e3, e0.fiducial_rms_m * 1e3, e1.position_rms_m * 1e3,
              e1.fiducial_rms_m * 1e3);
  EXPECT_NEAR(e1.position_rms_m, e0.position_rms_m, 1e-4);
  EXPECT_NEAR(e1.fiducial_rms_m, e0.fiducial_rms_m, 1e-4);
  EXPECT_NEAR(r1.summary.rms_px, r0.summary.rms_px, 1e-3);
  ExpectHonest(r1, far.true_poses, 4.0, 2);
  // The covariances do not depend on where the origin is.
  ASSERT_EQ(r0.summary.covariances.size(), r1.summary.covariances.size());
  for (size_t k = 0; k < r0.summary.covariances.size(); ++k) {
    EXPECT_NEAR(r1.summary.covariances[k].covariance(0, 0),
                r0.summary.covariances[k].covariance(0, 0),
                0.05 * r0.summary.covariances[k].covariance(0, 0));
  }
}

TEST(CalibrationStability, FiducialSeenInASingleFrame) {
  testing::SyntheticData d = Office(100);
  // Keep fiducial 0 in one frame only.
  int keep_frame = -1;
  std::vector<Observation> kept;
  for (const Observation& ob : d.problem.observations) {
    if (ob.fiducial == 0) {
      if (keep_frame < 0) keep_frame = ob.frame;
      if (ob.frame != keep_frame) continue;
    }
    kept.push_back(ob);
  }
  ASSERT_GE(keep_frame, 0);
  d.problem.observations = kept;
  ASSERT_EQ(d.problem.ObservationsPerFiducial()[0], 4);
  BundleOptions o;
  o.covariance_frames = -1;
  const BundleResult r = BundleAdjust(d.problem, o);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  EXPECT_TRUE(Finite(r));
  // The lone fiducial stays near its prior and the truth (it only has one view to move it).
  EXPECT_LT((r.fiducials[0].translation() - d.true_tags[0].translation()).norm(), 0.15);
  ExpectHonest(r, d.true_poses, 4.0, 5);
}

TEST(CalibrationStability, NonFiniteDetectionsAreRejectedAndCounted) {
  const testing::SyntheticData clean = Office(60);
  const testing::SyntheticData dirty = Office(60, 12);
  EXPECT_EQ(dirty.non_finite_added, 12);
  EXPECT_EQ(dirty.problem.rejected.non_finite, 12);
  EXPECT_EQ(dirty.problem.observations.size(), clean.problem.observations.size());
  BundleOptions o;
  o.covariance_frames = 0;
  const BundleResult a = BundleAdjust(clean.problem, o);
  const BundleResult b = BundleAdjust(dirty.problem, o);
  EXPECT_EQ(b.summary.rejected.non_finite, 12);
  EXPECT_TRUE(Finite(b));
  for (size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_TRUE(a.poses[i].translation().isApprox(b.poses[i].translation(), 1e-12));
  }
  // Intrinsic calibration counts none of them either.
  IntrinsicsOptions io;
  io.models = {"paraboloid"};
  const IntrinsicsResult ir = CalibrateIntrinsics(dirty.problem, io);
  EXPECT_EQ(ir.fits[0].observations_used + ir.fits[0].observations_dropped,
            static_cast<int>(clean.problem.observations.size()));
}

TEST(CalibrationStability, NoFiducialAtAllIsAClearErrorOrAnHonestRefusal) {
  testing::SyntheticData d = Office(30);
  d.problem.observations.clear();
  // Intrinsics need corners: a clear error.
  try {
    CalibrateIntrinsics(d.problem);
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no observations"), std::string::npos) << e.what();
  }
  // Bundle adjustment: odometry alone leaves the run's place in the world free, so no
  // covariance is claimed.
  BundleOptions o;
  const BundleResult r = BundleAdjust(d.problem, o);
  EXPECT_TRUE(Finite(r));
  EXPECT_FALSE(r.summary.covariance_ok);
  EXPECT_FALSE(r.summary.covariance_message.empty());
  EXPECT_EQ(r.summary.fiducials_unobserved, static_cast<int>(d.problem.fiducials.size()));
}

// The alternation on the same hard cases: only two tags, a tag seen in one frame, coordinates
// 10 km out, no tag at all. Finite, and as close to the truth as the joint solve (within a
// few millimetres), or (no tag) finite with the poses following the odometry.
TEST(CalibrationStability, AlternationOnTheHardCases) {
  BundleOptions alt;
  alt.strategy = BundleStrategy::kAlternation;
  alt.covariance_frames = 0;
  BundleOptions joint;
  joint.covariance_frames = 0;
  auto compare = [&](const char* name, const testing::SyntheticData& d) {
    const BundleResult a = BundleAdjust(d.problem, alt);
    const BundleResult j = BundleAdjust(d.problem, joint);
    ASSERT_TRUE(a.summary.usable) << name << ": " << a.summary.message;
    EXPECT_TRUE(Finite(a)) << name;
    const testing::Errors ea =
        testing::Compare(a.poses, a.fiducials, d.true_poses, d.true_tags, false);
    const testing::Errors ej =
        testing::Compare(j.poses, j.fiducials, d.true_poses, d.true_tags, false);
    std::printf(
        "%s: alternation pose %.2f mm fid %.2f mm (%zu rounds), joint pose %.2f mm fid %.2f mm\n",
        name, ea.position_rms_m * 1e3, ea.fiducial_rms_m * 1e3, a.summary.rounds.size() - 1,
        ej.position_rms_m * 1e3, ej.fiducial_rms_m * 1e3);
    EXPECT_LT(ea.position_rms_m, ej.position_rms_m + 0.005) << name;
    EXPECT_LT(ea.fiducial_rms_m, ej.fiducial_rms_m + 0.01) << name;
  };
  {
    const std::vector<scene::Fiducial> tags = {WallTag(0, {0, 0, 1.0}, {0, 1, 0}),
                                               WallTag(1, {1.5, 0, 1.1}, {0, 1, 0})};
    std::vector<SE3d> poses;
    poses.reserve(30);
    for (int i = 0; i < 30; ++i) {
      poses.push_back(CameraAt(0.2 + 0.04 * i, 1.5 + 0.03 * i, 0.01 * i));
    }
    compare("two fiducials", testing::MakeSyntheticFromPoses(poses, tags, Options()));
  }
  testing::SyntheticData d = Office(100);
  {
    testing::SyntheticData one = d;
    int keep_frame = -1;
    std::vector<Observation> kept;
    for (const Observation& ob : one.problem.observations) {
      if (ob.fiducial == 0) {
        if (keep_frame < 0) keep_frame = ob.frame;
        if (ob.frame != keep_frame) continue;
      }
      kept.push_back(ob);
    }
    one.problem.observations = kept;
    compare("a tag in one frame", one);
  }
  compare("10 km out", TenKilometresOut(d));
  {
    testing::SyntheticData none = d;
    none.problem.observations.clear();
    const BundleResult a = BundleAdjust(none.problem, alt);
    EXPECT_TRUE(Finite(a));
    EXPECT_EQ(a.summary.fiducial_step_frames, 0);
  }
}

TEST(CalibrationStability, IntrinsicsWithTooFewCornersSayWhy) {
  const std::vector<scene::Fiducial> tags = {WallTag(0, {0, 0, 1.0}, {0, 1, 0})};
  const testing::SyntheticData d =
      testing::MakeSyntheticFromPoses({CameraAt(0, 1.5, 0)}, tags, Options());
  ASSERT_EQ(d.problem.observations.size(), 4u);
  const IntrinsicsResult r = CalibrateIntrinsics(d.problem);
  ASSERT_EQ(r.fits.size(), 3u);
  // The ideal model (3 parameters) is just determined with the planar prior; the others are not.
  EXPECT_TRUE(std::isfinite(r.fits[0].rms_px));
  for (size_t k = 1; k < r.fits.size(); ++k) {
    EXPECT_FALSE(r.fits[k].converged);
    EXPECT_NE(r.fits[k].message.find("too few"), std::string::npos) << r.fits[k].message;
  }
}

}  // namespace
}  // namespace soi::calib
