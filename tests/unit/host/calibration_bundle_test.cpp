// Bundle adjustment on a small synthetic office run with ground truth: both strategies, each
// linear solver, the gauge, the planar prior, covariances and option checks.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <stdexcept>

#include "calibration_synthetic.hpp"
#include "soi/host/calibration/bundle.hpp"
#include "soi/host/calibration/report.hpp"

namespace soi::calib {
namespace {

testing::SyntheticData OfficeRun(int frames, std::uint64_t seed = 5) {
  testing::SyntheticOptions o;
  o.scene_file = std::string(SOI_SCENES_DIR) + "/office.yaml";
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.frames = frames;
  o.step_m = 0.15;
  o.line_spacing_m = 0.5;
  o.pixel_sigma = 0.5;
  o.prior_error_max_m = 0.10;
  o.seed = seed;
  auto d = testing::MakeSynthetic(o);
  EXPECT_TRUE(d.ok()) << d.status().ToString();
  return std::move(d).value();
}

void Print(const char* what, const BundleResult& r, const testing::Errors& e) {
  std::printf("%s: %s\n  pose %.2f mm %.3f deg, fiducials %.2f mm\n", what,
              r.summary.BriefReport().c_str(), e.position_rms_m * 1e3, e.rotation_rms_deg,
              e.fiducial_rms_m * 1e3);
}

TEST(CalibrationBundle, JointSolveRecoversPosesAndFiducials) {
  const testing::SyntheticData d = OfficeRun(150);
  ASSERT_GT(d.problem.observations.size(), 2000u);
  const testing::Errors before = testing::Compare(
      [&] {
        std::vector<SE3d> v;
        for (const Frame& f : d.problem.frames) v.push_back(f.T_world_camera);
        return v;
      }(),
      [&] {
        std::vector<SE3d> v;
        for (const FiducialPrior& f : d.problem.fiducials) v.push_back(f.T_world_tag);
        return v;
      }(),
      d.true_poses, d.true_tags, true);
  const BundleResult r = BundleAdjust(d.problem);
  const testing::Errors e = testing::Compare(r.poses, r.fiducials, d.true_poses, d.true_tags, true);
  Print("joint", r, e);
  EXPECT_TRUE(r.summary.usable);
  EXPECT_TRUE(r.summary.converged) << r.summary.message;
  EXPECT_EQ(r.summary.linear_solver, "DENSE_SCHUR");  // 150 frames: the dense Schur size
  EXPECT_LT(r.summary.final_cost, r.summary.initial_cost);
  EXPECT_LT(r.summary.rms_px, 0.6);
  EXPECT_LT(e.position_rms_m, 0.01);
  EXPECT_LT(e.rotation_rms_deg, 0.2);
  EXPECT_LT(e.fiducial_rms_m, 0.01);
  EXPECT_LT(e.position_rms_m, 0.5 * before.position_rms_m);
  EXPECT_LT(e.fiducial_rms_m, 0.5 * before.fiducial_rms_m);
  // Cost history: starts at the initial cost, ends at the final one, time never goes back.
  ASSERT_GE(r.summary.cost_history.size(), 2u);
  EXPECT_DOUBLE_EQ(r.summary.cost_history.front().cost, r.summary.initial_cost);
  EXPECT_NEAR(r.summary.cost_history.back().cost, r.summary.final_cost,
              1e-6 * r.summary.initial_cost);
  for (size_t k = 1; k < r.summary.cost_history.size(); ++k) {
    EXPECT_GE(r.summary.cost_history[k].time_s, r.summary.cost_history[k - 1].time_s);
  }
  // Covariances: symmetric positive definite, and honest: the true error sits within a few
  // sigma of the estimate for most covariance frames.
  ASSERT_TRUE(r.summary.covariance_ok) << r.summary.covariance_message;
  ASSERT_EQ(r.summary.covariances.size(), 20u);
  int within = 0;
  for (const PoseCovariance& c : r.summary.covariances) {
    EXPECT_TRUE(c.covariance.isApprox(c.covariance.transpose(), 1e-9));
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(c.covariance);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0);
    const double sx = std::sqrt(c.covariance(0, 0));
    EXPECT_GT(sx, 1e-5);
    EXPECT_LT(sx, 0.05);
    const double ex = r.poses[static_cast<size_t>(c.frame)].translation().x() -
                      d.true_poses[static_cast<size_t>(c.frame)].translation().x();
    within += std::abs(ex) < 3 * sx;
  }
  EXPECT_GE(within, 16);
  // JSON and HTML carry the result.
  const nlohmann::json j = BundleToJson(d.problem, r);
  EXPECT_EQ(j["frames"].size(), d.problem.frames.size());
  EXPECT_EQ(j["pose_covariances"].size(), 20u);
  const std::string html = BundleReportHtml(r);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("polyline"), std::string::npos);
}

// A surveyed map at 1 cm with one tag misread by 15 cm along its wall: the robust prior gives
// way to the images, the tag is reported by id, the others are not, and the misread tag ends
// near its true place.
TEST(CalibrationBundle, AMisrecordedSurveyTagIsFlaggedById) {
  testing::SyntheticOptions o;
  o.scene_file = std::string(SOI_SCENES_DIR) + "/office.yaml";
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.frames = 150;
  o.step_m = 0.15;
  o.line_spacing_m = 0.5;
  o.prior_error_max_m = 0.01;
  o.prior_sigma_position_m = 0.01;
  o.prior_sigma_rotation_rad = 0.0175;
  o.seed = 5;
  auto made = testing::MakeSynthetic(o);
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  testing::SyntheticData d = std::move(made).value();
  const std::size_t bad = 2;
  ASSERT_GT(d.problem.fiducials.size(), bad);
  FiducialPrior& f = d.problem.fiducials[bad];
  const Vec3d along_wall = f.T_world_tag.rotate(Vec3d::UnitX());
  f.T_world_tag = SE3d(f.T_world_tag.rotation(), f.T_world_tag.translation() + 0.15 * along_wall);

  const BundleResult r = BundleAdjust(d.problem);
  const testing::Errors e =
      testing::Compare(r.poses, r.fiducials, d.true_poses, d.true_tags, false);
  Print("misread tag", r, e);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  ASSERT_EQ(r.summary.prior_outliers.size(), 1u) << r.summary.BriefReport();
  EXPECT_EQ(r.summary.prior_outliers[0].id, d.problem.fiducials[bad].id);
  EXPECT_GT(r.summary.prior_outliers[0].moved_m, 0.10);
  EXPECT_NE(r.summary.BriefReport().find("disagree with the survey"), std::string::npos);
  const double bad_error_m =
      (r.fiducials[bad].translation() - d.true_tags[bad].translation()).norm();
  EXPECT_LT(bad_error_m, 0.02) << "the misread tag is placed by the images, not the survey";
  EXPECT_LT(e.position_rms_m, 0.01);
  EXPECT_LT(e.fiducial_rms_m, 0.01);
}

TEST(CalibrationBundle, AlternationReachesTheJointAnswer) {
  const testing::SyntheticData d = OfficeRun(150);
  BundleOptions o;
  o.strategy = BundleStrategy::kAlternation;
  o.covariance_frames = 0;
  int calls = 0;
  o.on_round = [&](const AlternationRound& r, const std::vector<SE3d>& poses,
                   const std::vector<SE3d>& tags) {
    EXPECT_EQ(r.round, calls++);
    EXPECT_EQ(poses.size(), d.problem.frames.size());
    EXPECT_EQ(tags.size(), d.problem.fiducials.size());
  };
  const BundleResult r = BundleAdjust(d.problem, o);
  const testing::Errors e = testing::Compare(r.poses, r.fiducials, d.true_poses, d.true_tags, true);
  Print("alternation", r, e);
  BundleOptions jo;
  jo.covariance_frames = 0;
  const BundleResult joint = BundleAdjust(d.problem, jo);
  EXPECT_TRUE(r.summary.usable);
  EXPECT_TRUE(r.summary.converged) << r.summary.message;
  EXPECT_LT(r.summary.final_cost, r.summary.initial_cost);
  // The fixed point is not the joint optimum (the tags see only the subset) but close to it.
  EXPECT_LT(r.summary.final_cost, 1.05 * joint.summary.final_cost);
  EXPECT_LT(e.position_rms_m, 0.01);
  EXPECT_LT(e.rotation_rms_deg, 0.2);
  EXPECT_LT(e.fiducial_rms_m, 0.01);
  // The subset: about a tenth of the frames, plus what the tags seen from few frames need.
  EXPECT_GE(r.summary.fiducial_step_frames, 15);
  EXPECT_LT(r.summary.fiducial_step_frames, 75);
  // Rounds: round 0 (the first pose step) and each later one reported, the stopping rule met
  // by the last; the history has the start, the first pose step and two half steps per round.
  ASSERT_GE(r.summary.rounds.size(), 2u);
  EXPECT_EQ(calls, static_cast<int>(r.summary.rounds.size()));
  EXPECT_LE(r.summary.rounds.back().max_pose_change_m, o.alternation_change_tolerance_m);
  EXPECT_EQ(r.summary.cost_history.size(), 2u + 2u * (r.summary.rounds.size() - 1));
  for (size_t k = 2; k < r.summary.rounds.size(); ++k) {
    EXPECT_LE(r.summary.rounds[k].cost, r.summary.rounds[k - 1].cost * (1 + 1e-9));
  }
  // The rounds go into bundle.json and its report.
  const nlohmann::json j = BundleToJson(d.problem, r);
  EXPECT_EQ(j["alternation_rounds"].size(), r.summary.rounds.size());
  EXPECT_EQ(j["fiducial_step_frames"], r.summary.fiducial_step_frames);
  EXPECT_NE(BundleReportHtml(r).find("Alternation rounds"), std::string::npos);
  // A round limit that stops it early says so.
  o.alternation_rounds = 1;
  o.alternation_change_tolerance_m = 0;
  o.on_round = nullptr;
  const BundleResult early = BundleAdjust(d.problem, o);
  EXPECT_FALSE(early.summary.converged);
  EXPECT_NE(early.summary.message.find("round limit"), std::string::npos);
  EXPECT_EQ(early.summary.rounds.size(), 2u);
}

TEST(CalibrationBundle, EverySolverGivesTheSameAnswer) {
  const testing::SyntheticData d = OfficeRun(120, 9);
  std::vector<BundleResult> results;
  for (LinearSolver s :
       {LinearSolver::kDenseSchur, LinearSolver::kSparseSchur, LinearSolver::kIterativeSchur}) {
    BundleOptions o;
    o.linear_solver = s;
    o.covariance_frames = 0;
    o.function_tolerance = 1e-10;
    results.push_back(BundleAdjust(d.problem, o));
    EXPECT_TRUE(results.back().summary.usable) << LinearSolverName(s);
  }
  EXPECT_EQ(results[0].summary.linear_solver, "DENSE_SCHUR");
  EXPECT_EQ(results[1].summary.linear_solver, "SPARSE_SCHUR");
  EXPECT_EQ(results[2].summary.linear_solver, "ITERATIVE_SCHUR");
  for (size_t k = 1; k < results.size(); ++k) {
    EXPECT_NEAR(results[k].summary.final_cost, results[0].summary.final_cost,
                1e-3 * results[0].summary.final_cost);
    double worst = 0;
    for (size_t i = 0; i < results[0].poses.size(); ++i) {
      worst = std::max(
          worst, (results[k].poses[i].translation() - results[0].poses[i].translation()).norm());
    }
    EXPECT_LT(worst, 1e-3) << results[k].summary.linear_solver;
  }
}

TEST(CalibrationBundle, AutoSolverFollowsTheProblemSize) {
  const testing::SyntheticData d = OfficeRun(60);
  BundleOptions o;
  o.covariance_frames = 0;
  o.max_iterations = 2;
  o.dense_schur_max_frames = 10;
  o.sparse_schur_max_frames = 100;
  EXPECT_EQ(BundleAdjust(d.problem, o).summary.linear_solver, "SPARSE_SCHUR");
  o.sparse_schur_max_frames = 20;
  EXPECT_EQ(BundleAdjust(d.problem, o).summary.linear_solver, "ITERATIVE_SCHUR");
}

TEST(CalibrationBundle, FirstPoseGaugeHoldsFrameZero) {
  const testing::SyntheticData d = OfficeRun(80);
  BundleOptions o;
  o.gauge = Gauge::kFirstPose;
  const BundleResult r = BundleAdjust(d.problem, o);
  EXPECT_TRUE(r.summary.usable);
  EXPECT_TRUE(
      r.poses[0].translation().isApprox(d.problem.frames[0].T_world_camera.translation(), 1e-12));
  for (const PoseCovariance& c : r.summary.covariances) EXPECT_NE(c.frame, 0);
}

TEST(CalibrationBundle, PlanarPriorStrengthIsAdjustable) {
  const testing::SyntheticData d = OfficeRun(80);
  BundleOptions o;
  o.covariance_frames = 0;
  auto tilt_rms = [&](double weight) {
    o.planar_weight = weight;
    const BundleResult r = BundleAdjust(d.problem, o);
    double s = 0;
    for (const SE3d& T : r.poses) s += T.rotate(Vec3d::UnitZ()).head<2>().squaredNorm();
    return std::sqrt(s / static_cast<double>(r.poses.size()));
  };
  const double free_tilt = tilt_rms(0.0), strong_tilt = tilt_rms(100.0);
  std::printf("tilt RMS: prior off %.5f rad, weight 100 %.5f rad\n", free_tilt, strong_tilt);
  EXPECT_LT(strong_tilt, 0.2 * free_tilt);
}

TEST(CalibrationBundle, OptionsAreValidatedBeforeSolving) {
  const testing::SyntheticData d = OfficeRun(20);
  std::string why;
  BundleOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.planar_weight = -1;
  why = o.Validate().message();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("planar_weight"), std::string::npos);
  EXPECT_THROW(BundleAdjust(d.problem, o), std::invalid_argument);
  o = {};
  o.strategy = BundleStrategy::kAlternation;
  o.alternation_pose_fraction = 0;
  why = o.Validate().message();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("alternation_pose_fraction"), std::string::npos);
  o.alternation_pose_fraction = 0.1;
  o.alternation_cost_tolerance = -1;
  why = o.Validate().message();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("alternation_cost_tolerance"), std::string::npos);
  o = {};
  o.sparse_schur_max_frames = 1;
  why = o.Validate().message();
  EXPECT_FALSE(why.empty());
  o = {};
  o.loss_scale = 0;
  why = o.Validate().message();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("loss_scale"), std::string::npos);
  CalibrationProblem bad = d.problem;
  bad.camera.parameters["focal_radius"] = -3;
  EXPECT_THROW(BundleAdjust(bad, BundleOptions{}), std::invalid_argument);
  EXPECT_THROW(BundleAdjust(CalibrationProblem{}, BundleOptions{}), std::invalid_argument);
  auto ls = ParseLinearSolver("sparse_schur");
  ASSERT_TRUE(ls.ok());
  EXPECT_EQ(*ls, LinearSolver::kSparseSchur);
  auto bad_solver = ParseLinearSolver("cholesky");
  ASSERT_FALSE(bad_solver.ok());
  EXPECT_NE(bad_solver.status().message().find("sparse_schur"), std::string::npos);
}

}  // namespace
}  // namespace soi::calib
