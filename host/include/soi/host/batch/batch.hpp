// Host batches as independent work units on an engine (docs/batch.md): `soi batch` splits a long
// host job into stages of tasks, each task one `soi` command line that writes its own files, and
// runs them with threads on this machine (engine "local") or as Slurm job arrays (engine
// "slurm": sbatch --array per stage, --dependency=afterok between stages, progress from squeue
// and the tasks' own records, a failed task retried and then reported by id).
//
// A batch is a directory:
//   plan.json                 the stages and their tasks (argv, declared outputs)
//   tasks/<stage>/<i>.json    a task's record, written by the task itself when it ends: attempt,
//                             exit status, seconds, host, and the SHA-256 of each output
//   logs/<stage>/<i>.log      the task's stdout and stderr, every attempt appended
//   work/, out/               the tasks' files (the plan names them)
// A task is done when its record says exit 0 and every output still has the recorded checksum;
// running a plan again (a resume) skips the done tasks, so a batch picks up after a failure.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::batch {

inline constexpr const char* kPlanFormat = "soi-batch-plan";
inline constexpr int kPlanVersion = 1;

struct Task {
  std::vector<std::string> argv;     // argv[0]: the program (absolute path)
  std::vector<std::string> outputs;  // files the task writes (absolute paths)
};

struct Stage {
  std::string name;  // a plain word: the folder of its records and logs
  std::vector<Task> tasks;
};

// Stages run in order; the tasks of one stage are independent of each other.
struct Plan {
  std::string kind;  // what the batch computes ("track")
  std::vector<Stage> stages;
  std::vector<std::string> results;  // the outputs a user compares (a subset of the tasks')
};

nlohmann::json PlanToJson(const Plan& plan);
Status WritePlan(const std::filesystem::path& dir, const Plan& plan);
// Errors name plan.json and the field.
Result<Plan> ReadPlan(const std::filesystem::path& dir);
// The same over the file's text; `source` names it in errors.
Result<Plan> ParsePlan(std::string_view text, const std::string& source);

struct TaskRecord {
  int attempt = 0;
  int exit_code = -1;  // the command's exit status; 128 + N for signal N
  double seconds = 0;
  std::string host;
  std::string error;  // why it did not run (spawn failure, an injected fault), else empty
  std::map<std::string, std::string> outputs;  // path -> SHA-256 (hex)
};

std::filesystem::path RecordPath(const std::filesystem::path& dir, const Plan& plan,
                                 std::size_t stage, std::size_t task);
std::filesystem::path LogPath(const std::filesystem::path& dir, const Plan& plan, std::size_t stage,
                              std::size_t task);
// The task's record, or kNotFound when it has none.
Result<TaskRecord> ReadRecord(const std::filesystem::path& dir, const Plan& plan, std::size_t stage,
                              std::size_t task);
// Done: exit 0 and every output present with its recorded checksum.
bool TaskDone(const std::filesystem::path& dir, const Plan& plan, std::size_t stage,
              std::size_t task);

// Runs one task here (what every engine ends in; `soi batch run-task` for Slurm's array
// elements): the command with its output appended to the log, then the record. The environment
// variable SOI_BATCH_FAULT="STAGE:INDEX:COUNT" makes the first COUNT attempts of that task fail
// with exit status 75 before running (fault injection for the engines' retry and resume; docs).
Result<TaskRecord> RunTask(const std::filesystem::path& dir, const Plan& plan, std::size_t stage,
                           std::size_t task);

struct EngineOptions {
  std::string engine = "local";          // "local" or "slurm"
  int jobs = 2;                          // tasks at once (slurm: the array's %limit)
  int retries = 1;                       // further attempts of a failed task
  std::string self;                      // the soi program Slurm's array elements run (absolute)
  std::string partition;                 // slurm: --partition (empty: the cluster's default)
  std::vector<std::string> sbatch_args;  // slurm: more sbatch options
  double poll_s = 0.5;                   // slurm: how often squeue is asked
  Status Validate() const;
};

struct StageReport {
  std::string name;
  std::size_t tasks = 0, done_before = 0, ran = 0, retried = 0;
  std::vector<std::size_t> failed;    // task indices that failed every attempt
  std::vector<std::string> failures;  // one line each: the task, its status, its log
  std::vector<std::string> jobs;      // slurm job ids submitted for the stage
  double wall_s = 0;  // from the stage's start (its submission) to its last task's end
  double task_s = 0;  // the tasks' own seconds, summed
};

struct BatchReport {
  std::string engine;
  std::vector<StageReport> stages;
  double wall_s = 0;
  bool ok() const;
  nlohmann::json ToJson() const;
};

// Runs the plan's pending tasks on the engine, stage after stage; `progress` receives a line
// now and then (null: none). The report says what failed, by stage and task; the Status is an
// error only when the engine could not run at all (no sbatch, a broken plan).
Result<BatchReport> RunPlan(const std::filesystem::path& dir, const Plan& plan,
                            const EngineOptions& options,
                            const std::function<void(const std::string&)>& progress = nullptr);

// Runs argv (no shell) and returns what it printed (stdout and stderr); kUnavailable with the
// command, its exit status and its output when it fails. The engines' sbatch, squeue and
// scancel, and a plan's questions to soi (`soi compress --count-groups`).
Result<std::string> CaptureOutput(const std::vector<std::string>& argv);

// The plan of `soi batch track`: per dataset, `records_per_task` records a task (`soi track
// DIR --records A:B --part`), then one merge task a dataset (`soi track DIR --from-parts`)
// writing out/<k>-<name>/detections-offline.json, the batch's results.
Result<Plan> TrackPlan(const std::filesystem::path& dir,
                       const std::vector<std::filesystem::path>& datasets,
                       std::size_t records_per_task, const std::string& soi, int threads);

// The plan of `soi batch compress`: `groups` reference groups of the run's tree (`soi compress
// RUN ARGS --count-groups` says how many), `groups_per_task` a task (`soi compress RUN ARGS
// --groups A:B --part`), then one task assembling out/sea.soi from the parts (`--from-parts`),
// the batch's result. `args` are soi compress's own options, the same in every task.
Result<Plan> CompressPlan(const std::filesystem::path& dir, const std::filesystem::path& run,
                          const std::vector<std::string>& args, std::size_t groups,
                          std::size_t groups_per_task, const std::string& soi);

}  // namespace soi::batch
