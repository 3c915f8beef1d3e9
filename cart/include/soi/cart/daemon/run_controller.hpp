// An automated zigzag capture run: the plan over the scene's walkable region, the path
// follower driven by the live pose, the progress file that lets a stopped or killed run resume
// from its last covered row, and the live coverage map.
//
// A run lives in its own folder under the daemon's data_dir:
//   <data_dir>/<run>/plan.json       the plan (written once, atomically)
//   <data_dir>/<run>/progress.json   covered rows and the position on the current row
//   <data_dir>/<run>/dataset/        the capture (common's dataset format)
//   <data_dir>/<run>/coverage.png    the coverage map, written when the run ends
//
// Thread-safety: Prepare/Begin/Update/Pause/End on the control thread; AddFrame from the
// capture pipeline's writer thread; snapshot()/Coverage() from any thread (a mutex guards what
// they read).
#pragma once

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>

#include "soi/cart/motion/coverage_map.hpp"
#include "soi/cart/motion/path_follower.hpp"
#include "soi/cart/motion/run_progress.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::cart::daemon {

enum class RunState { kIdle, kRunning, kPaused, kDone, kStopped };
std::string_view RunStateName(RunState s);

struct RunSnapshot {
  RunState state = RunState::kIdle;
  std::string name;
  std::string end_reason;
  int rows_done = 0;
  int rows_total = 0;
  int row = -1;
  double cross_track_m = 0;
  std::uint64_t plan_hash = 0;
  double path_length_m = 0;
  double planned_coverage = 0;
};

class RunController {
 public:
  RunController(const scene::Scene& scene, std::filesystem::path data_dir,
                motion::FollowerOptions follower);

  // Plans a new run `name` (or loads the plan and progress of an existing one when `resume`),
  // making its folder. The run is running from here (Update commands zero until Begin).
  // kFailedPrecondition for a new run whose folder exists, or a resume whose plan or progress is
  // missing or does not match.
  Status Prepare(const std::string& name, const coverage::ZigzagOptions& options, bool resume,
                 std::optional<geom::Vec2d> start);
  // Starts (or resumes) following from `pose`.
  Status Begin(const motion::PoseEstimate& pose);
  // One control step; the follower's command (zero when not running).
  motion::FollowerCommand Update(const motion::PoseEstimate& pose, double dt_s);
  void Pause();
  // Resumes a paused run from `pose` (the follower re-plans its approach).
  Status Resume(const motion::PoseEstimate& pose);
  // Ends the run: saves the progress and writes the coverage map. `done` says it completed.
  void End(bool done, const std::string& reason);

  // A frame was written at (x, y) (the writer thread).
  void AddFrame(double x, double y);

  bool active() const;  // running or paused
  RunSnapshot snapshot() const;
  std::optional<motion::CompactCoverage> Coverage() const;
  std::optional<coverage::ZigzagPlan> plan() const;
  std::filesystem::path run_dir() const;
  std::filesystem::path dataset_dir() const { return run_dir() / "dataset"; }
  // Whether the run's dataset already holds frames (a resumed run appends to it).
  bool dataset_exists() const;

 private:
  Status SaveProgress();

  const scene::Scene& scene_;
  std::filesystem::path data_dir_;
  motion::FollowerOptions follower_options_;
  coverage::WalkableRegion region_;
  Status region_status_;

  // Control thread.
  std::optional<motion::PathFollower> follower_;
  std::int64_t last_progress_save_ns_ = 0;
  double since_save_s_ = 0;

  mutable std::mutex mu_;  // guards the members below
  std::optional<coverage::ZigzagPlan> plan_;
  std::optional<motion::RunProgress> progress_;
  std::optional<motion::CoverageMap> coverage_;
  std::filesystem::path run_dir_;
  RunSnapshot snap_;
};

}  // namespace soi::cart::daemon
