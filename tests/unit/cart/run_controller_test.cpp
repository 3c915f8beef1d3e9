// RunController in-process (the daemon's automated zigzag run): planned over the office, driven
// by its own commands on an ideal differential-drive cart, it covers every row, writes its plan,
// progress and coverage map, and a run stopped half way resumes from its covered rows.
#include "soi/cart/daemon/run_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "soi/common/scene/scene.hpp"
#include "temp_path.hpp"

#ifndef SOI_SCENES_DIR
#define SOI_SCENES_DIR "scenes"
#endif

namespace soi::cart::daemon {
namespace {

namespace fs = std::filesystem;

class RunControllerInProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = sim::hil::TempPath("soi-run-controller");
    fs::remove_all(dir_);
    auto s = scene::LoadScene(fs::path(SOI_SCENES_DIR) / "office.yaml");
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    scene_ = std::move(*s);
    options_.row_spacing = 0.5;
    options_.speed = options_.transit_speed = 0.5;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Steps the run on an ideal cart (it moves exactly as commanded) until it reports done or
  // `max_steps` pass; the pose it ends at.
  motion::PoseEstimate Drive(RunController& run, motion::PoseEstimate pose, int max_steps,
                             bool* done) {
    constexpr double kDt = 0.02;
    *done = false;
    for (int k = 0; k < max_steps && !*done; ++k) {
      const motion::FollowerCommand cmd = run.Update(pose, kDt);
      pose.pose.x += cmd.v * std::cos(pose.pose.theta) * kDt;
      pose.pose.y += cmd.v * std::sin(pose.pose.theta) * kDt;
      pose.pose.theta = geom::WrapAngle(pose.pose.theta + cmd.w * kDt);
      if (k % 10 == 0) run.AddFrame(pose.pose.x, pose.pose.y);
      *done = cmd.done;
    }
    return pose;
  }

  motion::PoseEstimate StartPose(const RunController& run) const {
    const auto plan = run.plan();
    motion::PoseEstimate p;
    p.pose = {plan->rows[0].start.x(), plan->rows[0].start.y(), 0.0};
    p.covariance = Eigen::Matrix3d::Identity() * 1e-6;
    return p;
  }

  fs::path dir_;
  scene::Scene scene_;
  coverage::ZigzagOptions options_;
};

TEST_F(RunControllerInProcess, CoversEveryRowAndWritesItsFiles) {
  RunController run(scene_, dir_, {});
  ASSERT_TRUE(run.Prepare("office-1", options_, false, std::nullopt).ok());
  ASSERT_TRUE(run.Begin(StartPose(run)).ok());
  bool done = false;
  Drive(run, StartPose(run), 200000, &done);
  ASSERT_TRUE(done) << run.snapshot().rows_done << " of " << run.snapshot().rows_total << " rows";
  run.End(true, "all rows covered");
  const RunSnapshot s = run.snapshot();
  EXPECT_EQ(s.state, RunState::kDone);
  EXPECT_GT(s.rows_total, 3);
  EXPECT_EQ(s.rows_done, s.rows_total);
  for (const char* f : {"plan.json", "progress.json", "coverage.png"})
    EXPECT_TRUE(fs::exists(run.run_dir() / f)) << f;
}

TEST_F(RunControllerInProcess, AStoppedRunResumesFromItsCoveredRows) {
  int rows_done = 0, rows_total = 0;
  motion::PoseEstimate where;
  {
    RunController run(scene_, dir_, {});
    ASSERT_TRUE(run.Prepare("office-2", options_, false, std::nullopt).ok());
    ASSERT_TRUE(run.Begin(StartPose(run)).ok());
    bool done = false;
    motion::PoseEstimate pose = StartPose(run);
    // Drive until about half the rows are covered.
    for (int chunk = 0; chunk < 400 && run.snapshot().rows_done * 2 < run.snapshot().rows_total;
         ++chunk)
      pose = Drive(run, pose, 100, &done);
    ASSERT_FALSE(done);
    run.End(false, "stopped by the operator");
    rows_done = run.snapshot().rows_done;
    rows_total = run.snapshot().rows_total;
    where = pose;
  }
  ASSERT_GT(rows_done, 0);
  RunController again(scene_, dir_, {});
  ASSERT_TRUE(again.Prepare("office-2", options_, true, std::nullopt).ok());
  EXPECT_EQ(again.snapshot().rows_done, rows_done);
  ASSERT_TRUE(again.Begin(where).ok());
  bool done = false;
  Drive(again, where, 200000, &done);
  EXPECT_TRUE(done);
  EXPECT_EQ(again.snapshot().rows_done, rows_total);
  // A new run of that name is refused: its folder holds the first one.
  RunController other(scene_, dir_, {});
  EXPECT_FALSE(other.Prepare("office-2", options_, false, std::nullopt).ok());
}

}  // namespace
}  // namespace soi::cart::daemon
