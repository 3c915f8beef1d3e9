// Closed-loop capture runs: the path follower drives hw_sim's CartPhysics over a plan of the
// office, with a perfect pose, then a drifting noisy pose corrected by jumps; resume after a
// stop; progress files; the coverage map of the run.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "soi/cart/motion/coverage_map.hpp"
#include "soi/cart/motion/path_follower.hpp"
#include "soi/cart/motion/plan_io.hpp"
#include "soi/cart/motion/run_progress.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"
#include "soi/common/image/png.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/cart_physics.hpp"

namespace soi::cart::motion {
namespace {

constexpr double kDt = 0.02;  // 50 Hz control loop

struct Office {
  scene::Scene scene;
  coverage::ZigzagPlan plan;
  std::vector<sim::Segment2> obstacles;
  CoverageOverlay overlay;
};

Office MakeOffice(double spacing) {
  Office o;
  auto sc = scene::LoadScene(std::filesystem::path(SOI_SCENES_DIR) / "office.yaml");
  EXPECT_TRUE(sc.ok()) << sc.status().ToString();
  o.scene = std::move(sc).value();
  auto region = coverage::WalkableRegionFromScene(o.scene, 0.0);
  EXPECT_TRUE(region.ok());
  coverage::ZigzagOptions opt;
  opt.row_spacing = spacing;
  opt.wall_margin = 0.05;
  auto plan = coverage::ZigzagPlanner(opt).Plan(*region, Vec2d(1.0, 1.5));
  EXPECT_TRUE(plan.ok()) << plan.status().ToString();
  o.plan = std::move(plan).value();
  const scene::FloorPlan fp(o.scene);
  for (const auto& w : fp.walls()) o.obstacles.push_back({w.a, w.b});
  for (const auto& ob : fp.obstacles()) {
    for (std::size_t i = 0; i < ob.size(); ++i)
      o.obstacles.push_back({ob[i], ob[(i + 1) % ob.size()]});
  }
  o.overlay.walls = fp.walls();
  o.overlay.obstacles = fp.obstacles();
  o.overlay.rows = o.plan.rows;
  return o;
}

// How the pose estimate departs from the truth.
struct EstimateModel {
  double noise_xy = 0, noise_theta = 0;
  double drift_per_s = 0;  // m/s of bias growth along +x, +y
  double fix_every_s = 0;  // the bias snaps to zero (a fiducial fix) this often
};

struct RunResult {
  int steps = 0;
  bool collided = false;
  bool done = false;
  double cross_track_rms = 0, cross_track_max = 0;  // true pose against the row, on rows
  double max_wheel = 0, max_wheel_step = 0;
  std::vector<int> completed;
};

RunResult Drive(const Office& o, sim::CartPhysics& cart, PathFollower& follower,
                RunProgress& progress, CoverageMap* map, const EstimateModel& em, int max_steps,
                int stop_after_rows = -1) {
  RunResult r;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0, 1);
  Vec2d bias(0, 0);
  double since_fix = 0, sum2 = 0, travelled = 0;
  int on_row_samples = 0;
  hal::WheelSpeeds last;
  Vec2d last_frame = cart.pose().translation();
  for (; r.steps < max_steps; ++r.steps) {
    const geom::SE2d truth = cart.pose();
    PoseEstimate est;
    est.pose = {truth.x + bias.x() + em.noise_xy * n01(rng),
                truth.y + bias.y() + em.noise_xy * n01(rng),
                truth.theta + em.noise_theta * n01(rng)};
    const double sigma = std::max(0.005, bias.norm());
    est.covariance.diagonal() << sigma * sigma, sigma * sigma, 0.01 * 0.01;
    const FollowerCommand cmd = follower.Update(est, kDt);
    r.max_wheel = std::max({r.max_wheel, std::abs(cmd.wheels.left), std::abs(cmd.wheels.right)});
    r.max_wheel_step = std::max({r.max_wheel_step, std::abs(cmd.wheels.left - last.left),
                                 std::abs(cmd.wheels.right - last.right)});
    last = cmd.wheels;
    if (cmd.completed_row >= 0) {
      EXPECT_TRUE(progress.MarkCovered(cmd.completed_row).ok());
      r.completed.push_back(cmd.completed_row);
      if (stop_after_rows > 0 && static_cast<int>(r.completed.size()) >= stop_after_rows) {
        // Stop in the middle of the next row: drive on a little, then stop.
        stop_after_rows = -2;
      }
    }
    if (cmd.row >= 0) {
      EXPECT_TRUE(progress.SetPosition(cmd.row, cmd.along_m).ok());
    }
    if (cmd.done) {
      r.done = true;
      break;
    }
    const sim::StepResult step = cart.Step(kDt, cmd.wheels.left, cmd.wheels.right);
    r.collided = r.collided || step.collided;
    if (cmd.row >= 0 && cmd.phase == FollowPhase::kDriving) {
      const coverage::ZigzagRow& row = o.plan.rows[cmd.row];
      const Vec2d u = (row.end - row.start).normalized();
      const Vec2d d = cart.pose().translation() - row.start;
      const double e = std::abs(u.x() * d.y() - u.y() * d.x());
      sum2 += e * e;
      ++on_row_samples;
      r.cross_track_max = std::max(r.cross_track_max, e);
      // A frame every 3 cm along the rows (where the capture pipeline triggers).
      travelled += (cart.pose().translation() - last_frame).norm();
      if (map && travelled >= 0.03) {
        map->AddFrame(cart.pose().x, cart.pose().y);
        travelled = 0;
      }
    }
    last_frame = cart.pose().translation();
    if (stop_after_rows == -2 && cmd.row >= 0 && cmd.along_m > 1.0) break;
    // Odometry drift, corrected by a fiducial fix (a jump in the estimate).
    since_fix += kDt;
    bias += Vec2d(em.drift_per_s, -0.5 * em.drift_per_s) * kDt;
    if (em.fix_every_s > 0 && since_fix >= em.fix_every_s) {
      bias.setZero();
      since_fix = 0;
    }
  }
  r.cross_track_rms = on_row_samples > 0 ? std::sqrt(sum2 / on_row_samples) : 0;
  return r;
}

FollowerOptions Opts() {
  FollowerOptions f;
  f.wheel_diameter_m = 0.165;
  f.track_width_m = 0.40;
  return f;
}

TEST(MotionRun, OfficePerfectPoseCoversAllRows) {
  const Office o = MakeOffice(0.04);
  sim::CartPhysics cart({}, o.obstacles, {1.0, 1.5, 0.0});
  PathFollower follower(o.plan, Opts());
  RunProgress progress(o.plan);
  ASSERT_TRUE(follower.Start(PoseEstimate(cart.pose()), &progress).ok());
  const Eigen::AlignedBox3d b3 = scene::FloorPlan(o.scene).Bounds();
  auto map = CoverageMap::Create(Eigen::AlignedBox2d(b3.min().head<2>(), b3.max().head<2>()),
                                 coverage::WalkableRegion(o.plan.region));
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  const RunResult r = Drive(o, cart, follower, progress, &*map, {}, 400000);
  EXPECT_TRUE(r.done);
  EXPECT_FALSE(r.collided);
  EXPECT_TRUE(progress.complete()) << progress.covered_count() << " of " << progress.row_count();
  EXPECT_LT(r.cross_track_rms, 0.005) << "max " << r.cross_track_max;
  EXPECT_LT(r.cross_track_max, 0.03);
  EXPECT_LE(r.max_wheel, Opts().max_wheel_rad_s + 1e-9);
  // The acceleration limits bound the change of each wheel per step: (a + yaw_accel * b/2) dt / r.
  const FollowerOptions f = Opts();
  const double bound =
      (f.max_accel + f.max_yaw_accel * f.track_width_m / 2) * kDt / (f.wheel_diameter_m / 2);
  EXPECT_LE(r.max_wheel_step, bound + 1e-9);
  std::cout << "office perfect pose: " << r.steps * kDt << " s simulated, cross-track RMS "
            << r.cross_track_rms * 1000 << " mm, max " << r.cross_track_max * 1000
            << " mm, plan estimate " << o.plan.stats.duration_s << " s\n";

  const CoverageStats cs = map->Stats();
  EXPECT_GT(cs.covered_fraction, 0.95);
  EXPECT_GT(cs.mean_density, 0);
  const auto tmp = std::filesystem::path(::testing::TempDir()) / "motion_office_coverage.png";
  ASSERT_TRUE(map->WritePng(tmp, o.overlay).ok());
  auto img = image::ReadPng(tmp);
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->width(), map->width() * 4);
  std::filesystem::create_directories(SOI_MOTION_ARTIFACT_DIR);
  ASSERT_TRUE(
      map->WritePng(std::filesystem::path(SOI_MOTION_ARTIFACT_DIR) / "motion_office_coverage.png",
                    o.overlay, 8)
          .ok());
  const CompactCoverage cc = map->Compact();
  EXPECT_EQ(cc.cells.size(), static_cast<std::size_t>(cc.width * cc.height));
  EXPECT_NE(cc.ToJson().find("\"soi.coverage\""), std::string::npos);
}

TEST(MotionRun, OfficeNoisyPoseWithFixJumps) {
  const Office o = MakeOffice(0.04);
  sim::CartPhysics cart({}, o.obstacles, {1.0, 1.5, 0.0});
  PathFollower follower(o.plan, Opts());
  RunProgress progress(o.plan);
  ASSERT_TRUE(follower.Start(PoseEstimate(cart.pose()), &progress).ok());
  EstimateModel em;
  em.noise_xy = 0.003;
  em.noise_theta = 0.003;
  em.drift_per_s = 0.001;  // 2 cm of drift before each fix
  em.fix_every_s = 20;
  const RunResult r = Drive(o, cart, follower, progress, nullptr, em, 400000);
  EXPECT_TRUE(r.done);
  EXPECT_FALSE(r.collided);
  EXPECT_TRUE(progress.complete());
  EXPECT_LT(r.cross_track_rms, 0.02) << "max " << r.cross_track_max;
  const FollowerOptions f = Opts();
  const double bound =
      (f.max_accel + f.max_yaw_accel * f.track_width_m / 2) * kDt / (f.wheel_diameter_m / 2);
  EXPECT_LE(r.max_wheel_step, bound + 1e-9);
  std::cout << "office noisy pose with jumps: cross-track RMS " << r.cross_track_rms * 1000
            << " mm, max " << r.cross_track_max * 1000 << " mm\n";
}

TEST(MotionRun, BigJumpKeepsCommandsBounded) {
  const Office o = MakeOffice(0.05);
  sim::CartPhysics cart({}, o.obstacles, {1.0, 1.5, 0.0});
  PathFollower follower(o.plan, Opts());
  ASSERT_TRUE(follower.Start(PoseEstimate(cart.pose())).ok());
  const FollowerOptions f = Opts();
  double max_w = 0, max_v = 0;
  for (int k = 0; k < 20000; ++k) {
    PoseEstimate est(cart.pose());
    if (k >= 3000 && k < 3400)
      est.pose = {cart.pose().x + 0.4, cart.pose().y - 0.3, cart.pose().theta + 2.5};
    const FollowerCommand cmd = follower.Update(est, kDt);
    max_w = std::max(max_w, std::abs(cmd.w));
    max_v = std::max(max_v, std::abs(cmd.v));
    cart.Step(kDt, cmd.wheels.left, cmd.wheels.right);
  }
  EXPECT_LE(max_w, f.max_yaw_rate + 1e-9);
  EXPECT_LE(max_v, o.plan.options.speed + 1e-9);
  // NaN pose: hold still.
  PoseEstimate nan_pose(geom::SE2d{NAN, 0, 0});
  FollowerCommand cmd;
  for (int k = 0; k < 200; ++k) cmd = follower.Update(nan_pose, kDt);
  EXPECT_EQ(cmd.phase, FollowPhase::kHolding);
  EXPECT_EQ(cmd.wheels.left, 0);
  EXPECT_EQ(cmd.wheels.right, 0);
}

TEST(MotionRun, ResumeAfterStopContinuesFromTheRightRow) {
  const Office o = MakeOffice(0.05);
  sim::CartPhysics cart({}, o.obstacles, {1.0, 1.5, 0.0});
  RunProgress progress(o.plan);
  const auto dir = std::filesystem::path(::testing::TempDir()) / "motion_resume";
  std::filesystem::create_directories(dir);
  const auto file = dir / "progress.json";
  const int half = static_cast<int>(o.plan.rows.size()) / 2;
  {
    PathFollower follower(o.plan, Opts());
    ASSERT_TRUE(follower.Start(PoseEstimate(cart.pose()), &progress).ok());
    const RunResult r = Drive(o, cart, follower, progress, nullptr, {}, 400000, half);
    ASSERT_FALSE(r.done);
    ASSERT_EQ(static_cast<int>(r.completed.size()), half);
    ASSERT_TRUE(progress.Save(file).ok());
  }
  // A daemon restart: the cart was pushed aside meanwhile.
  cart.set_pose({cart.pose().x, cart.pose().y, cart.pose().theta + 1.0});
  auto loaded = RunProgress::Load(file, o.plan);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->covered_count(), half);
  EXPECT_EQ(loaded->FirstUncovered(), half);
  EXPECT_EQ(loaded->current_row(), half);
  EXPECT_GT(loaded->along(), 0.9);
  PathFollower follower(o.plan, Opts());
  ASSERT_TRUE(follower.Start(PoseEstimate(cart.pose()), &*loaded).ok());
  FollowerCommand cmd = follower.Update(PoseEstimate(cart.pose()), kDt);
  EXPECT_EQ(cmd.next_row, half);
  // The approach ends on the stopped row, near where it stopped, not at the row start.
  for (int k = 0; k < 20000 && cmd.row < 0; ++k) {
    cart.Step(kDt, cmd.wheels.left, cmd.wheels.right);
    cmd = follower.Update(PoseEstimate(cart.pose()), kDt);
  }
  EXPECT_EQ(cmd.row, half);
  EXPECT_GT(cmd.along_m, loaded->along() - Opts().resume_overlap_m - 0.01);
  EXPECT_LT(cmd.along_m, loaded->along());
  const RunResult r = Drive(o, cart, follower, *loaded, nullptr, {}, 400000);
  EXPECT_TRUE(r.done);
  EXPECT_FALSE(r.collided);
  EXPECT_TRUE(loaded->complete());
  ASSERT_FALSE(r.completed.empty());
  EXPECT_EQ(r.completed.front(), half);
  for (int row : r.completed)
    EXPECT_GE(row, half) << "row " << row << " was covered before the stop";
}

TEST(MotionRun, ProgressOfAnotherPlanIsRefused) {
  const Office a = MakeOffice(0.05);
  const Office b = MakeOffice(0.04);
  RunProgress progress(a.plan);
  ASSERT_TRUE(progress.MarkCovered(0).ok());
  const auto file = std::filesystem::path(::testing::TempDir()) / "motion_progress_other.json";
  ASSERT_TRUE(progress.Save(file).ok());
  auto loaded = RunProgress::Load(file, b.plan);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(loaded.status().message().find("plan changed"), std::string::npos)
      << loaded.status().message();
  EXPECT_NE(loaded.status().message().find(PlanHashHex(a.plan)), std::string::npos);
  PathFollower follower(b.plan, Opts());
  EXPECT_FALSE(follower.Start(PoseEstimate(geom::SE2d{1, 1.5, 0}), &progress).ok());
  EXPECT_FALSE(progress.MarkCovered(100000).ok());
  auto junk = RunProgress::FromJson("{\"format_version\": 1, \"kind\": \"soi.run_progress\"}",
                                    "p.json", a.plan);
  ASSERT_FALSE(junk.ok());
  EXPECT_NE(junk.status().message().find("plan_hash"), std::string::npos)
      << junk.status().message();
}

TEST(MotionRun, CoverageMapCountsAndDensity) {
  coverage::WalkableRegion square({coverage::RegionPolygon{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {}}});
  auto map = CoverageMap::Create(Eigen::AlignedBox2d(Vec2d(0, 0), Vec2d(1, 1)), square, {0.1});
  ASSERT_TRUE(map.ok());
  EXPECT_EQ(map->width(), 10);
  EXPECT_TRUE(map->AddFrame(0.05, 0.05));
  EXPECT_TRUE(map->AddFrame(0.06, 0.04));
  EXPECT_FALSE(map->AddFrame(5, 5));
  EXPECT_EQ(map->count(0, 0), 2u);
  const CoverageStats s = map->Stats();
  EXPECT_EQ(s.walkable_cells, 100);
  EXPECT_EQ(s.covered_cells, 1);
  EXPECT_NEAR(s.mean_density, 2.0, 1e-9);  // 2 frames per m^2
  EXPECT_EQ(s.min_density, 0);
  EXPECT_NEAR(s.max_density, 200, 1e-9);
  EXPECT_EQ(s.frames_outside, 1);
  EXPECT_EQ(map->Compact().cells[0], 2);
  EXPECT_FALSE(
      CoverageMap::Create(Eigen::AlignedBox2d(Vec2d(0, 0), Vec2d(1, 1)), square, {0}).ok());
}

}  // namespace
}  // namespace soi::cart::motion
