// The engines of `soi batch` (docs/batch.md): local threads, or Slurm job arrays.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "process.hpp"
#include "soi/host/batch/batch.hpp"

namespace soi::batch {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
using Progress = std::function<void(const std::string&)>;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::vector<std::size_t> Pending(const fs::path& dir, const Plan& plan, std::size_t stage) {
  std::vector<std::size_t> out;
  for (std::size_t t = 0; t < plan.stages[stage].tasks.size(); ++t)
    if (!TaskDone(dir, plan, stage, t)) out.push_back(t);
  return out;
}

// What a failed task's record (or its absence) says, with its log.
std::string Failure(const fs::path& dir, const Plan& plan, std::size_t stage, std::size_t task) {
  std::ostringstream s;
  s << plan.stages[stage].name << "[" << task << "]: ";
  auto r = ReadRecord(dir, plan, stage, task);
  if (!r.ok()) {
    s << "no record (killed, or never started)";
  } else {
    s << "attempt " << r->attempt << " exit " << r->exit_code;
    if (!r->error.empty()) s << " (" << r->error << ")";
    if (r->exit_code == 0) s << " (an output changed since it was recorded)";
  }
  s << "; log " << LogPath(dir, plan, stage, task).string();
  return s.str();
}

// The stage's report once it ended: `failed` its tasks still not done (each Pending() hashes
// every output again, so the caller passes the list it has).
void Finish(const fs::path& dir, const Plan& plan, std::size_t stage,
            std::vector<std::size_t> failed, StageReport* rep) {
  rep->failed = std::move(failed);
  for (std::size_t t : rep->failed) rep->failures.push_back(Failure(dir, plan, stage, t));
  rep->task_s = 0;
  for (std::size_t t = 0; t < plan.stages[stage].tasks.size(); ++t) {
    auto r = ReadRecord(dir, plan, stage, t);
    if (r.ok()) rep->task_s += r->seconds;
  }
}

// ------------------------------------------------------------------------------------ local

// Returns the tasks that failed every attempt.
std::vector<std::size_t> RunLocalStage(const fs::path& dir, const Plan& plan, std::size_t stage,
                                       const EngineOptions& o, const Progress& progress,
                                       StageReport* rep) {
  std::vector<std::size_t> todo = Pending(dir, plan, stage);
  rep->done_before = plan.stages[stage].tasks.size() - todo.size();
  for (int attempt = 0; attempt <= o.retries && !todo.empty(); ++attempt) {
    if (attempt > 0) rep->retried += todo.size();
    std::atomic<std::size_t> next{0}, finished{0};
    std::mutex mutex;
    auto worker = [&] {
      for (std::size_t k; (k = next++) < todo.size();) {
        (void)RunTask(dir, plan, stage, todo[k]);
        const std::size_t f = ++finished;
        if (progress) {
          std::lock_guard lock(mutex);
          progress(plan.stages[stage].name + ": " + std::to_string(f) + "/" +
                   std::to_string(todo.size()) + " tasks ended" +
                   (attempt > 0 ? " (retry " + std::to_string(attempt) + ")" : ""));
        }
      }
    };
    std::vector<std::thread> threads;
    const int n = std::min<int>(o.jobs, static_cast<int>(todo.size()));
    for (int k = 0; k < n; ++k) threads.emplace_back(worker);
    for (std::thread& t : threads) t.join();
    if (attempt == 0) rep->ran = todo.size();
    todo = Pending(dir, plan, stage);
  }
  return todo;
}

// ------------------------------------------------------------------------------------ slurm

std::string Ids(const std::vector<std::size_t>& ids) {
  std::string s;
  for (std::size_t k : ids) s += (s.empty() ? "" : ",") + std::to_string(k);
  return s;
}

// One array job of `ids` of the stage; `after`: the job it waits for (afterok), or empty.
Result<std::string> Submit(const fs::path& dir, const Plan& plan, std::size_t stage,
                           const std::vector<std::size_t>& ids, const std::string& after,
                           const EngineOptions& o) {
  const std::string name = plan.stages[stage].name;
  std::error_code ec;
  fs::create_directories(dir / "logs" / name, ec);
  std::vector<std::string> argv{"sbatch",
                                "--parsable",
                                "--job-name=soi-" + plan.kind + "-" + name,
                                "--array=" + Ids(ids) + "%" + std::to_string(o.jobs),
                                "--output=" + (dir / "logs" / name / "slurm-%A_%a.out").string(),
                                "--kill-on-invalid-dep=yes",
                                "--ntasks=1"};
  if (!after.empty()) argv.push_back("--dependency=afterok:" + after);
  if (!o.partition.empty()) argv.push_back("--partition=" + o.partition);
  argv.insert(argv.end(), o.sbatch_args.begin(), o.sbatch_args.end());
  argv.push_back("--wrap=exec " + detail::ShellQuote(o.self) + " batch run-task " +
                 detail::ShellQuote(dir.string()) + " " + std::to_string(stage) +
                 " $SLURM_ARRAY_TASK_ID");
  SOI_ASSIGN_OR_RETURN(std::string out, CaptureOutput(argv));
  // --parsable: "jobid" or "jobid;cluster".
  std::string id = out.substr(0, out.find_first_of(";\n"));
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    return Unavailable("sbatch answered '" + out + "', expected a job id");
  return id;
}

// The job's array elements still in the queue, by state (PENDING, RUNNING, ...).
Result<std::map<std::string, int>> QueueStates(const std::string& job) {
  SOI_ASSIGN_OR_RETURN(std::string out,
                       CaptureOutput({"squeue", "-h", "-r", "-j", job, "-o", "%T"}));
  std::map<std::string, int> states;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) ++states[line];
  return states;
}

// Waits for the job to leave the queue, reporting the stage's progress.
Status Wait(const fs::path& dir, const Plan& plan, std::size_t stage, const std::string& job,
            std::size_t tasks, const EngineOptions& o, const Progress& progress) {
  std::string last;
  for (;;) {
    auto states = QueueStates(job);
    // squeue forgets a job some time after it ends and then refuses its id: gone either way.
    if (!states.ok() && states.status().message().find("Invalid job id") != std::string::npos)
      break;
    SOI_RETURN_IF_ERROR(states.status());
    std::size_t done = 0;
    for (std::size_t t = 0; t < tasks; ++t)
      if (fs::exists(RecordPath(dir, plan, stage, t))) ++done;
    std::ostringstream line;
    line << plan.stages[stage].name << " (job " << job << "): " << done << "/" << tasks
         << " tasks have a record";
    for (const auto& [state, n] : *states) line << ", " << n << " " << state;
    if (progress && line.str() != last) progress(line.str());
    last = line.str();
    if (states->empty()) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(o.poll_s));
  }
  return Status::Ok();
}

Status RunSlurm(const fs::path& dir, const Plan& plan, const EngineOptions& o,
                const Progress& progress, BatchReport* report) {
  // Every stage is submitted at once, each waiting for the one before (afterok): Slurm starts a
  // stage the moment the last stage ends, without this program in the loop. A failed task
  // breaks the chain (the later jobs are cancelled as their dependency can no longer hold); it
  // is retried alone and the later stages submitted again after it.
  const auto t0 = Clock::now();
  std::vector<std::string> jobs(plan.stages.size());
  // The tasks not done yet of each stage (a resume skips the rest), as this run found them.
  std::vector<std::vector<std::size_t>> pending(plan.stages.size());
  for (std::size_t s = 0; s < plan.stages.size(); ++s) {
    pending[s] = Pending(dir, plan, s);
    report->stages[s].done_before = plan.stages[s].tasks.size() - pending[s].size();
  }
  auto submit_from = [&](std::size_t first) -> Status {
    std::string after = first > 0 ? jobs[first - 1] : "";
    for (std::size_t s = first; s < plan.stages.size(); ++s) {
      StageReport& rep = report->stages[s];
      // A later stage runs once the stage before has ended well (afterok).
      const std::vector<std::size_t>& ids = pending[s];
      if (ids.empty()) {
        jobs[s].clear();
        continue;
      }
      SOI_ASSIGN_OR_RETURN(jobs[s], Submit(dir, plan, s, ids, after, o));
      rep.jobs.push_back(jobs[s]);
      if (progress)
        progress(plan.stages[s].name + ": job " + jobs[s] + " of " + std::to_string(ids.size()) +
                 " tasks submitted" + (after.empty() ? "" : " after job " + after));
      after = jobs[s];
    }
    return Status::Ok();
  };
  SOI_RETURN_IF_ERROR(submit_from(0));
  // A stage's wall time runs from the end of the one before (when Slurm may start it) to its
  // own end, so the stages' times add up to the batch's.
  Clock::time_point stage_start = t0;
  for (std::size_t s = 0; s < plan.stages.size(); ++s) {
    StageReport& rep = report->stages[s];
    rep.ran = plan.stages[s].tasks.size() - rep.done_before;
    if (!jobs[s].empty()) {
      SOI_RETURN_IF_ERROR(Wait(dir, plan, s, jobs[s], plan.stages[s].tasks.size(), o, progress));
    }
    std::vector<std::size_t> failed = Pending(dir, plan, s);
    for (int attempt = 1; attempt <= o.retries && !failed.empty(); ++attempt) {
      // The later stages' jobs wait on one that failed: cancel them (if Slurm has not yet).
      for (std::size_t l = s + 1; l < jobs.size(); ++l)
        if (!jobs[l].empty()) (void)CaptureOutput({"scancel", jobs[l]});
      rep.retried += failed.size();
      if (progress)
        progress(plan.stages[s].name + ": " + std::to_string(failed.size()) +
                 " tasks failed, retry " + std::to_string(attempt) + ": " + Ids(failed));
      SOI_ASSIGN_OR_RETURN(jobs[s], Submit(dir, plan, s, failed, "", o));
      rep.jobs.push_back(jobs[s]);
      SOI_RETURN_IF_ERROR(submit_from(s + 1));
      SOI_RETURN_IF_ERROR(Wait(dir, plan, s, jobs[s], plan.stages[s].tasks.size(), o, progress));
      failed = Pending(dir, plan, s);
    }
    rep.wall_s = Since(stage_start);
    stage_start = Clock::now();
    Finish(dir, plan, s, std::move(failed), &rep);
    if (!rep.failed.empty()) {
      for (std::size_t l = s + 1; l < jobs.size(); ++l)
        if (!jobs[l].empty()) (void)CaptureOutput({"scancel", jobs[l]});
      break;  // the later stages need this one's outputs
    }
  }
  report->wall_s = Since(t0);
  return Status::Ok();
}

}  // namespace

Result<std::string> CaptureOutput(const std::vector<std::string>& argv) {
  std::string out;
  SOI_ASSIGN_OR_RETURN(int code, detail::RunProcess(argv, {}, &out));
  if (code != 0) {
    std::string cmd;
    for (const std::string& a : argv) cmd += (cmd.empty() ? "" : " ") + a;
    while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
    return Unavailable(cmd + ": exit " + std::to_string(code) + ": " + out);
  }
  return out;
}

Status EngineOptions::Validate() const {
  if (engine != "local" && engine != "slurm")
    return InvalidArgument("engine: expected local or slurm, got '" + engine + "'");
  if (jobs < 1 || jobs > 4096) return InvalidArgument("jobs: expected 1..4096");
  if (retries < 0 || retries > 20) return InvalidArgument("retries: expected 0..20");
  if (engine == "slurm" && (self.empty() || !fs::path(self).is_absolute()))
    return InvalidArgument("self: the slurm engine needs the soi program's absolute path");
  if (!(poll_s > 0) || !std::isfinite(poll_s)) return InvalidArgument("poll_s: expected > 0");
  return Status::Ok();
}

bool BatchReport::ok() const {
  std::size_t failed = 0;
  for (const StageReport& s : stages) failed += s.failed.size();
  return failed == 0;
}

nlohmann::json BatchReport::ToJson() const {
  nlohmann::json st = nlohmann::json::array();
  for (const StageReport& s : stages) {
    st.push_back({{"name", s.name},
                  {"tasks", s.tasks},
                  {"done_before", s.done_before},
                  {"ran", s.ran},
                  {"retried", s.retried},
                  {"failed", s.failed},
                  {"failures", s.failures},
                  {"jobs", s.jobs},
                  {"wall_s", s.wall_s},
                  {"task_s", s.task_s}});
  }
  return {{"engine", engine}, {"ok", ok()}, {"wall_s", wall_s}, {"stages", st}};
}

Result<BatchReport> RunPlan(const fs::path& dir, const Plan& plan, const EngineOptions& options,
                            const Progress& progress) {
  SOI_RETURN_IF_ERROR(options.Validate());
  BatchReport report;
  report.engine = options.engine;
  for (const Stage& s : plan.stages) {
    StageReport r;
    r.name = s.name;
    r.tasks = s.tasks.size();
    report.stages.push_back(r);
  }
  const fs::path abs = fs::absolute(dir);
  if (options.engine == "slurm") {
    SOI_RETURN_IF_ERROR(RunSlurm(abs, plan, options, progress, &report));
    return report;
  }
  const auto t0 = Clock::now();
  for (std::size_t s = 0; s < plan.stages.size(); ++s) {
    StageReport& rep = report.stages[s];
    const auto ts = Clock::now();
    std::vector<std::size_t> failed = RunLocalStage(abs, plan, s, options, progress, &rep);
    rep.wall_s = Since(ts);
    Finish(abs, plan, s, std::move(failed), &rep);
    if (!rep.failed.empty()) break;
  }
  report.wall_s = Since(t0);
  return report;
}

}  // namespace soi::batch
