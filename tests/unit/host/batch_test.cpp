// soi batch's plan, records and local engine (host/batch): GIVEN plans of shell tasks, WHEN they
// run, THEN each task's record holds its exit status and its outputs' checksums, a task is done
// only while its outputs still match, a failed task is retried and then reported by id with its
// log, a resume runs only what is not done, and bad plans and options name the field.
#include "soi/host/batch/batch.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "soi/common/digest/sha256.hpp"

namespace soi::batch {
namespace {

namespace fs = std::filesystem;

class Batch : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("batch-") + info->name() + "-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ::unsetenv("SOI_BATCH_FAULT");
  }
  void TearDown() override {
    ::unsetenv("SOI_BATCH_FAULT");
    fs::remove_all(dir_);
  }
  // Stage "make": task k writes k into out/k.txt; stage "sum": one task concatenates them.
  Plan TwoStages(int n) {
    Plan p;
    p.kind = "test";
    Stage make{"make", {}}, sum{"sum", {}};
    std::string cat = "cat";
    for (int k = 0; k < n; ++k) {
      const std::string out = (dir_ / "out" / (std::to_string(k) + ".txt")).string();
      make.tasks.push_back({{"/bin/sh", "-c", "echo " + std::to_string(k) + " > " + out}, {out}});
      cat += " " + out;
    }
    const std::string total = (dir_ / "out" / "all.txt").string();
    sum.tasks.push_back({{"/bin/sh", "-c", cat + " > " + total}, {total}});
    p.stages = {make, sum};
    p.results = {total};
    return p;
  }
  EngineOptions Local(int retries = 1) {
    EngineOptions o;
    o.jobs = 2;
    o.retries = retries;
    return o;
  }
  fs::path dir_;
};

TEST_F(Batch, ThePlanRoundTripsAndABrokenOneNamesTheField) {
  const Plan p = TwoStages(3);
  ASSERT_TRUE(WritePlan(dir_, p).ok());
  auto back = ReadPlan(dir_);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(PlanToJson(*back), PlanToJson(p));
  std::ofstream(dir_ / "plan.json")
      << R"({"format":"soi-batch-plan","version":1,"stages":[{"name":"a b","tasks":[]}]})";
  auto bad = ReadPlan(dir_);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("stages[0].name: expected a plain word"), std::string::npos)
      << bad.status().ToString();
}

TEST_F(Batch, EveryTaskRecordsItsStatusAndItsOutputsChecksums) {
  const Plan p = TwoStages(4);
  ASSERT_TRUE(WritePlan(dir_, p).ok());
  auto report = RunPlan(dir_, p, Local());
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_TRUE(report->ok());
  std::ifstream all(dir_ / "out" / "all.txt");
  std::stringstream text;
  text << all.rdbuf();
  EXPECT_EQ(text.str(), "0\n1\n2\n3\n");
  auto r = ReadRecord(dir_, p, 0, 2);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->exit_code, 0);
  EXPECT_EQ(r->attempt, 1);
  const std::string out = p.stages[0].tasks[2].outputs[0];
  EXPECT_EQ(r->outputs.at(out), *Sha256File(out));
  EXPECT_TRUE(TaskDone(dir_, p, 0, 2));
  // An output changed since: the task is no longer done, and a resume runs it (and only it).
  std::ofstream(out) << "changed\n";
  EXPECT_FALSE(TaskDone(dir_, p, 0, 2));
  auto again = RunPlan(dir_, p, Local());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->stages[0].done_before, 3u);
  EXPECT_EQ(again->stages[0].ran, 1u);
  EXPECT_TRUE(TaskDone(dir_, p, 0, 2));
}

TEST_F(Batch, AFailedTaskIsRetriedAndThenReportedByIdWithItsLog) {
  const Plan p = TwoStages(3);
  ::setenv("SOI_BATCH_FAULT", "make:1:1", 1);  // the first attempt of make[1] fails
  auto once = RunPlan(dir_, p, Local(1));
  ASSERT_TRUE(once.ok());
  EXPECT_TRUE(once->ok());
  EXPECT_EQ(once->stages[0].retried, 1u);
  EXPECT_EQ(ReadRecord(dir_, p, 0, 1)->attempt, 2);

  fs::remove_all(dir_ / "tasks");
  ::setenv("SOI_BATCH_FAULT", "make:2:9", 1);  // every attempt of make[2] fails
  auto failing = RunPlan(dir_, p, Local(1));
  ASSERT_TRUE(failing.ok());
  EXPECT_FALSE(failing->ok());
  ASSERT_EQ(failing->stages[0].failed, std::vector<std::size_t>{2});
  EXPECT_NE(failing->stages[0].failures[0].find("make[2]: attempt 2 exit 75"), std::string::npos)
      << failing->stages[0].failures[0];
  EXPECT_NE(failing->stages[0].failures[0].find(LogPath(dir_, p, 0, 2).string()),
            std::string::npos);
  EXPECT_EQ(failing->stages[1].ran, 0u) << "the next stage needs the failed task's output";
  ::unsetenv("SOI_BATCH_FAULT");
  auto resumed = RunPlan(dir_, p, Local(1));
  ASSERT_TRUE(resumed.ok());
  EXPECT_TRUE(resumed->ok());
  EXPECT_EQ(resumed->stages[0].done_before, 2u);
  EXPECT_EQ(resumed->stages[0].ran, 1u);
}

TEST_F(Batch, ACommandThatExitsWellWithoutItsOutputHasFailed) {
  Plan p;
  p.kind = "test";
  p.stages = {{"lie", {{{"/bin/true"}, {(dir_ / "never.txt").string()}}}}};
  auto r = RunPlan(dir_, p, Local(0));
  ASSERT_TRUE(r.ok());
  ASSERT_FALSE(r->ok());
  EXPECT_NE(r->stages[0].failures[0].find("declared output missing"), std::string::npos)
      << r->stages[0].failures[0];
}

TEST_F(Batch, BadOptionsNameTheField) {
  EngineOptions o;
  o.engine = "pbs";
  EXPECT_NE(o.Validate().message().find("engine"), std::string::npos);
  o.engine = "slurm";
  o.self = "soi";
  EXPECT_NE(o.Validate().message().find("absolute path"), std::string::npos);
  o = EngineOptions{};
  o.jobs = 0;
  EXPECT_NE(o.Validate().message().find("jobs"), std::string::npos);
}

}  // namespace
}  // namespace soi::batch
