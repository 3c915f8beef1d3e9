// `soi batch track DATASET... --out BATCH [--records-per-task N] [--engine local|slurm] ...`,
// `soi batch resume BATCH [...]`, `soi batch status BATCH` and `soi batch run-task BATCH STAGE
// INDEX` (what a Slurm array element runs): host jobs as work units on an engine (host/batch,
// docs/batch.md).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "commands.hpp"
#include "soi/host/batch/batch.hpp"

namespace soi::cli {

namespace {

namespace fs = std::filesystem;

struct EngineArgs {
  batch::EngineOptions o;
  void Add(CLI::App* c) {
    c->add_option("--engine", o.engine, "local (threads here) or slurm (job arrays)")
        ->check(CLI::IsMember({"local", "slurm"}))
        ->capture_default_str();
    c->add_option("--jobs", o.jobs, "tasks at once (slurm: the array's % limit)")
        ->check(CLI::Range(1, 4096))
        ->capture_default_str();
    c->add_option("--retries", o.retries, "further attempts of a failed task")
        ->check(CLI::Range(0, 20))
        ->capture_default_str();
    c->add_option("--partition", o.partition, "slurm: the partition");
    c->add_option("--sbatch-arg", o.sbatch_args, "slurm: one more sbatch option (repeatable)");
  }
};

std::string Self() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? "" : p.string();
}

// A batch directory holds one plan: an existing one must be the same (then this resumes).
void WritePlanOnce(const char* cmd, const std::string& dir, const batch::Plan& plan) {
  auto existing = batch::ReadPlan(dir);
  if (existing.ok()) {
    if (batch::PlanToJson(*existing) != batch::PlanToJson(plan))
      Fail(cmd, kExitUsage, dir + " holds another batch's plan; choose another --out or remove it");
  } else if (const Status w = batch::WritePlan(dir, plan); !w.ok()) {
    Fail(cmd, kExitOutputError, w.ToString());
  }
}

void Run(const char* cmd, const fs::path& dir, const batch::Plan& plan, EngineArgs e) {
  e.o.self = Self();
  auto report = batch::RunPlan(dir, plan, e.o, [](const std::string& line) {
    std::fprintf(stderr, "batch: %s\n", line.c_str());
  });
  if (!report.ok()) Fail(cmd, ExitCodeFor(report.status()), report.status().ToString());
  const nlohmann::json j = report->ToJson();
  std::ofstream(dir / "report.json") << j.dump(1) << "\n";
  std::printf("batch %s on %s: %.1f s\n", plan.kind.c_str(), e.o.engine.c_str(), report->wall_s);
  for (const batch::StageReport& s : report->stages) {
    std::string jobs;
    for (const std::string& id : s.jobs) jobs += (jobs.empty() ? "; jobs " : ",") + id;
    std::printf(
        "  %-8s %zu tasks: %zu done before, %zu ran, %zu retried, %zu failed; %.1f s wall, "
        "%.1f s in tasks%s\n",
        s.name.c_str(), s.tasks, s.done_before, s.ran, s.retried, s.failed.size(), s.wall_s,
        s.task_s, jobs.c_str());
    for (const std::string& f : s.failures) std::printf("    FAILED %s\n", f.c_str());
  }
  if (!report->ok()) {
    Fail(cmd, kExitCorrupt,
         "tasks failed (above); fix their cause and run `soi batch resume " + dir.string() + "`");
  }
  for (const std::string& r : plan.results) std::printf("  result %s\n", r.c_str());
}

}  // namespace

void RegisterBatchCommands(CLI::App& app) {
  CLI::App* b = app.add_subcommand("batch", "Host jobs as work units on threads or Slurm");
  b->require_subcommand(1);

  struct TrackArgs {
    std::vector<std::string> datasets;
    std::string out;
    std::size_t records = 200;
    int threads = 1;
    EngineArgs engine;
  };
  auto t = std::make_shared<TrackArgs>();
  CLI::App* tr = b->add_subcommand(
      "track", "soi track of runs split into work units of N records, merged per run");
  tr->add_option("datasets", t->datasets, "capture datasets (or run directories)")->required();
  tr->add_option("--out", t->out, "the batch's directory (plan, records, logs, results)")
      ->required();
  tr->add_option("--records-per-task", t->records, "records a detection task")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  tr->add_option("--threads", t->threads, "threads of each task")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  t->engine.Add(tr);
  tr->callback([t] {
    const char* cmd = "batch track";
    std::vector<fs::path> ds(t->datasets.begin(), t->datasets.end());
    const std::string self = Self();
    auto plan = batch::TrackPlan(t->out, ds, t->records, self, t->threads);
    if (!plan.ok()) Fail(cmd, ExitCodeFor(plan.status()), plan.status().ToString());
    WritePlanOnce(cmd, t->out, *plan);
    Run(cmd, t->out, *plan, t->engine);
  });

  struct CompressArgs {
    std::string run, out;
    std::size_t groups = 8;
    EngineArgs engine;
  };
  auto c = std::make_shared<CompressArgs>();
  CLI::App* co = b->add_subcommand(
      "compress",
      "soi compress of a run split into work units of reference groups, then assembled; the "
      "options from the first it does not know on are soi compress's own (--width 512 ...)");
  co->add_option("run", c->run, "the run (or its dataset) to compress")->required();
  co->add_option("--out", c->out, "the batch's directory (the result: out/sea.soi)")->required();
  co->add_option("--groups-per-task", c->groups, "reference groups an encoding task")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  c->engine.Add(co);
  co->prefix_command();
  co->callback([c, co] {
    const char* cmd = "batch compress";
    const std::vector<std::string> extra = co->remaining();
    const std::string self = Self();
    // The tree's group count, from soi compress itself (it plans the tree the same way).
    std::vector<std::string> count{self, "compress", c->run};
    count.insert(count.end(), extra.begin(), extra.end());
    count.insert(count.end(), {"-o", "/dev/null", "--count-groups"});
    auto answer = batch::CaptureOutput(count);
    if (!answer.ok()) Fail(cmd, kExitCannotOpen, answer.status().ToString());
    const std::string& text = *answer;
    std::size_t groups = 0;
    try {
      groups = std::stoul(text);
    } catch (const std::exception&) {
      Fail(cmd, kExitCannotOpen, "soi compress --count-groups answered '" + text + "'");
    }
    auto plan = batch::CompressPlan(c->out, c->run, extra, groups, c->groups, self);
    if (!plan.ok()) Fail(cmd, ExitCodeFor(plan.status()), plan.status().ToString());
    WritePlanOnce(cmd, c->out, *plan);
    Run(cmd, c->out, *plan, c->engine);
  });

  struct ResumeArgs {
    std::string dir;
    EngineArgs engine;
  };
  auto r = std::make_shared<ResumeArgs>();
  CLI::App* re =
      b->add_subcommand("resume", "run a batch's tasks that are not done (after a failure)");
  re->add_option("batch", r->dir, "the batch's directory")->required();
  r->engine.Add(re);
  re->callback([r] {
    auto plan = batch::ReadPlan(r->dir);
    if (!plan.ok()) Fail("batch resume", kExitCannotOpen, plan.status().ToString());
    Run("batch resume", r->dir, *plan, r->engine);
  });

  auto s = std::make_shared<std::string>();
  CLI::App* st = b->add_subcommand("status", "each stage's tasks: done, failed, not run");
  st->add_option("batch", *s, "the batch's directory")->required();
  st->callback([s] {
    auto plan = batch::ReadPlan(*s);
    if (!plan.ok()) Fail("batch status", kExitCannotOpen, plan.status().ToString());
    for (std::size_t k = 0; k < plan->stages.size(); ++k) {
      std::size_t done = 0, failed = 0, none = 0;
      for (std::size_t i = 0; i < plan->stages[k].tasks.size(); ++i) {
        if (batch::TaskDone(*s, *plan, k, i)) {
          ++done;
        } else if (batch::ReadRecord(*s, *plan, k, i).ok()) {
          ++failed;
        } else {
          ++none;
        }
      }
      std::printf("%-8s %zu tasks: %zu done, %zu failed, %zu not run\n",
                  plan->stages[k].name.c_str(), plan->stages[k].tasks.size(), done, failed, none);
    }
  });

  struct TaskArgs {
    std::string dir;
    std::size_t stage = 0, index = 0;
  };
  auto k = std::make_shared<TaskArgs>();
  CLI::App* rt = b->add_subcommand(
      "run-task", "run one task of a batch here (what a Slurm array element runs)");
  rt->add_option("batch", k->dir, "the batch's directory")->required();
  rt->add_option("stage", k->stage, "stage index")->required();
  rt->add_option("index", k->index, "task index")->required();
  rt->callback([k] {
    auto plan = batch::ReadPlan(k->dir);
    if (!plan.ok()) Fail("batch run-task", kExitCannotOpen, plan.status().ToString());
    auto rec = batch::RunTask(k->dir, *plan, k->stage, k->index);
    if (!rec.ok()) Fail("batch run-task", ExitCodeFor(rec.status()), rec.status().ToString());
    if (rec->exit_code != 0) {
      Fail("batch run-task", rec->exit_code,
           "task " + std::to_string(k->index) + " of stage " + plan->stages[k->stage].name +
               " failed (exit " + std::to_string(rec->exit_code) + "); log " +
               batch::LogPath(k->dir, *plan, k->stage, k->index).string());
    }
  });
}

}  // namespace soi::cli
