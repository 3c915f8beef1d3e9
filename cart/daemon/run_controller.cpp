#include "soi/cart/daemon/run_controller.hpp"

#include <utility>

#include "soi/cart/motion/plan_io.hpp"
#include "soi/common/core/log.hpp"

namespace soi::cart::daemon {

namespace fs = std::filesystem;

std::string_view RunStateName(RunState s) {
  switch (s) {
    case RunState::kIdle: return "idle";
    case RunState::kRunning: return "running";
    case RunState::kPaused: return "paused";
    case RunState::kDone: return "done";
    case RunState::kStopped: return "stopped";
  }
  return "?";
}

RunController::RunController(const scene::Scene& scene, fs::path data_dir,
                             motion::FollowerOptions follower)
    : scene_(scene), data_dir_(std::move(data_dir)), follower_options_(follower) {
  Result<coverage::WalkableRegion> r = coverage::WalkableRegionFromScene(scene, 0.0);
  if (r.ok()) {
    region_ = std::move(*r);
  } else {
    region_status_ = r.status();
  }
}

bool RunController::active() const {
  std::lock_guard lock(mu_);
  return snap_.state == RunState::kRunning || snap_.state == RunState::kPaused;
}

fs::path RunController::run_dir() const {
  std::lock_guard lock(mu_);
  return run_dir_;
}

bool RunController::dataset_exists() const {
  std::error_code ec;
  return fs::exists(dataset_dir() / "metadata.json", ec);
}

Status RunController::Prepare(const std::string& name, const coverage::ZigzagOptions& options,
                              bool resume, std::optional<geom::Vec2d> start) {
  if (active()) return FailedPrecondition("a run is already active");
  SOI_RETURN_IF_ERROR(region_status_);
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    return InvalidArgument("run name '" + name + "': expected a plain folder name");
  const fs::path dir = data_dir_ / name;
  std::error_code ec;
  coverage::ZigzagPlan plan;
  std::optional<motion::RunProgress> progress;
  if (resume) {
    SOI_ASSIGN_OR_RETURN(plan, motion::LoadPlan(dir / "plan.json"));
    Result<motion::RunProgress> p = motion::RunProgress::Load(dir / "progress.json", plan);
    if (p.ok()) {
      progress = std::move(*p);
    } else if (p.status().code() == StatusCode::kNotFound) {
      progress.emplace(plan);  // killed before the first row ended
    } else {
      return p.status().WithContext("resuming run '" + name + "'");
    }
  } else {
    if (fs::exists(dir, ec)) {
      return FailedPrecondition("run '" + name + "' exists in " + data_dir_.string() +
                                "; resume it or choose another name");
    }
    SOI_ASSIGN_OR_RETURN(plan, coverage::ZigzagPlanner(options).Plan(region_, std::move(start)));
    fs::create_directories(dir, ec);
    if (ec) return IoError("creating run folder " + dir.string() + ": " + ec.message());
    SOI_RETURN_IF_ERROR(motion::SavePlan(dir / "plan.json", plan));
    progress.emplace(plan);
  }
  SOI_ASSIGN_OR_RETURN(motion::CoverageMap cov,
                       motion::CoverageMap::Create(region_.Bounds(), region_));
  std::lock_guard lock(mu_);
  run_dir_ = dir;
  snap_ = {};
  // Running from here: the daemon holds the wheels still until the first fix, then Begin()s.
  snap_.state = RunState::kRunning;
  snap_.name = name;
  snap_.rows_total = static_cast<int>(plan.rows.size());
  snap_.rows_done = progress->covered_count();
  snap_.plan_hash = motion::PlanHash(plan);
  snap_.path_length_m = plan.stats.path_length;
  snap_.planned_coverage = plan.stats.covered_fraction;
  plan_ = std::move(plan);
  progress_ = std::move(progress);
  coverage_ = std::move(cov);
  return Status::Ok();
}

Status RunController::Begin(const motion::PoseEstimate& pose) {
  std::lock_guard lock(mu_);
  if (!plan_) return FailedPrecondition("no run prepared");
  follower_.emplace(*plan_, follower_options_);
  SOI_RETURN_IF_ERROR(follower_->Start(pose, &*progress_));
  snap_.state = RunState::kRunning;
  GetLogger("cart.run")
      ->info("run '{}': {} rows ({} of them in {} dense areas), {} covered, {:.1f} m of path",
             snap_.name, snap_.rows_total, plan_->stats.dense_rows,
             plan_->options.dense_areas.size(), snap_.rows_done, snap_.path_length_m);
  return Status::Ok();
}

motion::FollowerCommand RunController::Update(const motion::PoseEstimate& pose, double dt_s) {
  motion::FollowerCommand cmd;
  {
    std::lock_guard lock(mu_);
    if (snap_.state != RunState::kRunning || !follower_) return cmd;
  }
  cmd = follower_->Update(pose, dt_s);
  bool save = false;
  {
    std::lock_guard lock(mu_);
    if (cmd.completed_row >= 0) {
      if (progress_->MarkCovered(cmd.completed_row).ok()) save = true;
    }
    if (cmd.row >= 0) (void)progress_->SetPosition(cmd.row, cmd.along_m);
    snap_.rows_done = progress_->covered_count();
    snap_.row = cmd.row;
    snap_.cross_track_m = cmd.cross_track_m;
  }
  since_save_s_ += dt_s;
  if (save || since_save_s_ >= 1.0) {
    since_save_s_ = 0;
    if (Status s = SaveProgress(); !s.ok()) GetLogger("cart.run")->warn("{}", s.ToString());
  }
  return cmd;
}

void RunController::Pause() {
  std::lock_guard lock(mu_);
  if (snap_.state == RunState::kRunning) snap_.state = RunState::kPaused;
}

Status RunController::Resume(const motion::PoseEstimate& pose) {
  {
    std::lock_guard lock(mu_);
    if (snap_.state != RunState::kPaused) return FailedPrecondition("the run is not paused");
  }
  return Begin(pose);
}

Status RunController::SaveProgress() {
  std::lock_guard lock(mu_);
  if (!progress_) return Status::Ok();
  return progress_->Save(run_dir_ / "progress.json");
}

void RunController::End(bool done, const std::string& reason) {
  auto log = GetLogger("cart.run");
  if (Status s = SaveProgress(); !s.ok()) log->warn("{}", s.ToString());
  std::lock_guard lock(mu_);
  if (snap_.state == RunState::kIdle && !plan_) return;
  snap_.state = done ? RunState::kDone : RunState::kStopped;
  snap_.end_reason = reason;
  follower_.reset();
  if (coverage_ && plan_) {
    motion::CoverageOverlay overlay;
    const scene::FloorPlan fp(scene_);
    overlay.walls = fp.walls();
    overlay.obstacles = fp.obstacles();
    overlay.rows = plan_->rows;
    if (Status s = coverage_->WritePng(run_dir_ / "coverage.png", overlay); !s.ok())
      log->warn("coverage map: {}", s.ToString());
    const motion::CoverageStats st = coverage_->Stats();
    log->info("run '{}' {}: {} of {} rows, {} frames, {:.1f}% of the floor covered ({})",
              snap_.name, done ? "done" : "stopped", snap_.rows_done, snap_.rows_total, st.frames,
              100 * st.covered_fraction, reason);
  }
}

void RunController::AddFrame(double x, double y) {
  std::lock_guard lock(mu_);
  if (coverage_) coverage_->AddFrame(x, y);
}

RunSnapshot RunController::snapshot() const {
  std::lock_guard lock(mu_);
  return snap_;
}

std::optional<motion::CompactCoverage> RunController::Coverage() const {
  std::lock_guard lock(mu_);
  if (!coverage_) return std::nullopt;
  return coverage_->Compact();
}

std::optional<coverage::ZigzagPlan> RunController::plan() const {
  std::lock_guard lock(mu_);
  return plan_;
}

}  // namespace soi::cart::daemon
