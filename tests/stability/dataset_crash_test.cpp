// Crash and out-of-space safety of the dataset writer, with real child processes: a writer is
// killed with SIGKILL at random moments, or runs into RLIMIT_FSIZE, and every frame it reported
// as committed must read back bit-exact; the tail is then trimmed and appending resumes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <random>

#include "dataset_test_util.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/dataset/writer.hpp"

namespace soi::dataset {
namespace {

using testing::MakeFrame;
using testing::MakeMetadata;
using testing::MakeRecord;
using testing::TempDir;

constexpr size_t kMinFrame = 100, kMaxFrame = 1200;

// Reads every u64 the child wrote; returns the last (the highest committed count), or
// `none` when the child wrote nothing.
uint64_t DrainCounts(int fd, uint64_t none = 0) {
  uint64_t last = none, v = 0;
  size_t have = 0;
  auto* p = reinterpret_cast<uint8_t*>(&v);
  for (;;) {
    const ssize_t r = ::read(fd, p + have, sizeof(v) - have);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    have += static_cast<size_t>(r);
    if (have == sizeof(v)) {
      last = v;
      have = 0;
    }
  }
  return last;
}

void ReportCount(int fd, uint64_t n) {
  // A u64 write to a pipe is atomic (below PIPE_BUF), so the parent never sees half of one.
  if (::write(fd, &n, sizeof(n)) != static_cast<ssize_t>(sizeof(n))) ::_exit(3);
}

// Every frame below `committed` is present and bit-exact; frames in [from, committed) are read.
void VerifyCommitted(const std::filesystem::path& dir, uint64_t from, uint64_t committed) {
  auto r = DatasetReader::Open(dir);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_GE((*r)->frame_count(), committed);
  for (uint64_t k = from; k < committed; ++k) {
    const FrameRecord& rec = (*r)->record(k);
    ASSERT_EQ(rec.frame_number, k);
    ASSERT_TRUE(testing::SameContent(rec, MakeRecord(k))) << "record of frame " << k;
    auto f = (*r)->ReadFrame(k);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    ASSERT_EQ(*f, MakeFrame(k, kMinFrame, kMaxFrame)) << "bytes of frame " << k;
  }
}

[[noreturn]] void RunChildWriter(const std::filesystem::path& dir, int fd, uint32_t every,
                                 uint64_t limit_frames) {
  WriterOptions opt;
  opt.segment_max_bytes =
      std::uint64_t{48} * 1024;  // roll often, so kills land around segment creation too
  opt.durability.every_frames = every;
  auto w = DatasetWriter::OpenForAppend(dir, opt);
  if (!w.ok()) ::_exit(2);
  uint64_t n = (*w)->appended_frames();
  uint64_t reported = (*w)->committed_frames();
  ReportCount(fd, reported);
  for (uint64_t i = 0; i < limit_frames; ++i, ++n) {
    if (!(*w)->Append(MakeRecord(n), MakeFrame(n, kMinFrame, kMaxFrame)).ok()) ::_exit(4);
    if ((*w)->committed_frames() != reported) {
      reported = (*w)->committed_frames();
      ReportCount(fd, reported);
    }
  }
  ::_exit(0);
}

TEST(DatasetCrash, SigkillAtRandomMomentsLosesNothingCommitted) {
  TempDir tmp("ds-crash", testing::FastScratchDir());
  {
    auto w = DatasetWriter::Create(tmp.path(), MakeMetadata());
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->Close().ok());
  }
  std::mt19937 rng(20240611);
  uint64_t committed = 0, verified = 0;
  int torn_seen = 0;
  constexpr int kTrials = 200;
  for (int trial = 0; trial < kTrials; ++trial) {
    auto rep = RepairDataset(tmp.path());
    ASSERT_TRUE(rep.ok()) << "trial " << trial << ": " << rep.status().ToString();
    ASSERT_FALSE(rep->before.has_corruption()) << "trial " << trial;
    if (rep->before.has_torn_tail() || rep->segment_bytes_trimmed > 0) ++torn_seen;
    ASSERT_NO_FATAL_FAILURE(VerifyCommitted(tmp.path(), verified, committed));
    verified = committed;

    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    // Policies cycle: commit every 1, 2 or 3 frames, or never (then the kill lands among the
    // plain appends, often between a frame's bytes and its record). Each child writes at most
    // 12 frames so the dataset, which every trial re-checks, stays small.
    const uint32_t every = static_cast<uint32_t>(trial % 4);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      RunChildWriter(tmp.path(), fds[1], every, 12);
    }
    ::close(fds[1]);
    uint64_t first_report = committed;
    if (trial % 10 != 0) {
      // Most kills land while appending: wait until the writer has opened the dataset. The rest
      // land anywhere, opening included.
      ASSERT_EQ(::read(fds[0], &first_report, sizeof(first_report)),
                static_cast<ssize_t>(sizeof(first_report)));
    }
    ::usleep(static_cast<useconds_t>(rng() % 400));
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    // A child killed before it opened the dataset reports nothing.
    const uint64_t reported = DrainCounts(fds[0], first_report);
    ::close(fds[0]);
    ASSERT_TRUE(WIFSIGNALED(status) || WEXITSTATUS(status) == 0)
        << "child writer failed with exit " << WEXITSTATUS(status);
    ASSERT_GE(reported, committed) << "trial " << trial;
    committed = reported;
    if (trial % 50 == 49) verified = 0;  // re-read everything now and then
  }
  // How often a kill left a torn tail or a partial frame; the unit tests cover trimming those
  // deterministically, so this is a figure for the log, not a condition.
  ::testing::Test::RecordProperty("trials_with_torn_tail", torn_seen);
  std::printf("%d of %d kills left a torn tail or a partial frame; %llu frames committed\n",
              torn_seen, kTrials, static_cast<unsigned long long>(committed));
  EXPECT_GT(committed, 0u);

  auto rep = RepairDataset(tmp.path());
  ASSERT_TRUE(rep.ok());
  ASSERT_NO_FATAL_FAILURE(VerifyCommitted(tmp.path(), 0, committed));
  auto r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok());
  const uint64_t n0 = (*r)->frame_count();
  r->reset();
  {
    auto w = DatasetWriter::OpenForAppend(tmp.path());
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    for (uint64_t n = n0; n < n0 + 20; ++n) {
      ASSERT_TRUE((*w)->Append(MakeRecord(n), MakeFrame(n, kMinFrame, kMaxFrame)).ok());
    }
    ASSERT_TRUE((*w)->Close().ok());
  }
  auto check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->issues.empty());
  EXPECT_EQ(check->frames_ok, n0 + 20);
  ASSERT_NO_FATAL_FAILURE(VerifyCommitted(tmp.path(), 0, n0 + 20));
}

struct SpaceCase {
  const char* name;
  uint64_t segment_max_bytes;
  size_t min_frame, max_frame;
  const char* full_file;  // which file runs into the limit
};

class DatasetOutOfSpace : public ::testing::TestWithParam<SpaceCase> {};

TEST_P(DatasetOutOfSpace, FileSizeLimitGivesAClearErrorAndLosesNothing) {
  const SpaceCase c = GetParam();
  TempDir tmp(std::string("ds-space-") + c.name);
  {
    auto w = DatasetWriter::Create(tmp.path(), MakeMetadata());
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->Close().ok());
  }
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(fds[0]);
    // Without this, crossing RLIMIT_FSIZE kills the process; ignored, write() fails with EFBIG.
    static_cast<void>(::signal(SIGXFSZ, SIG_IGN));
    const rlimit lim{rlim_t{64} * 1024, rlim_t{64} * 1024};
    if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(10);
    WriterOptions opt;
    opt.segment_max_bytes = c.segment_max_bytes;
    opt.durability.every_frames = 3;
    auto w = DatasetWriter::OpenForAppend(tmp.path(), opt);
    if (!w.ok()) ::_exit(11);
    for (uint64_t n = 0; n < 100000; ++n) {
      const Status st = (*w)->Append(MakeRecord(n, 2), MakeFrame(n, c.min_frame, c.max_frame));
      if (!st.ok()) {
        if (st.code() != StatusCode::kOutOfSpace) ::_exit(12);
        if (st.message().find(c.full_file) == std::string::npos) ::_exit(13);
        if (st.message().find("frame " + std::to_string(n)) == std::string::npos) ::_exit(14);
        // The failed frame was rolled back; what came before can still be committed.
        if (!(*w)->Commit().ok()) ::_exit(15);
        ReportCount(fds[1], (*w)->committed_frames());
        ::_exit(0);
      }
      ReportCount(fds[1], (*w)->committed_frames());
    }
    ::_exit(16);
  }
  ::close(fds[1]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const uint64_t committed = DrainCounts(fds[0]);
  ::close(fds[0]);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << "child exit code names the failed expectation";
  ASSERT_GT(committed, 5u);

  auto check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  EXPECT_FALSE(check->has_corruption());
  EXPECT_EQ(check->frames_ok, committed);
  auto rep = RepairDataset(tmp.path());
  ASSERT_TRUE(rep.ok());
  auto r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok());
  ASSERT_EQ((*r)->frame_count(), committed);
  for (uint64_t k = 0; k < committed; ++k) {
    EXPECT_TRUE(testing::SameContent((*r)->record(k), MakeRecord(k, 2)));
    auto f = (*r)->ReadFrame(k);
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(*f, MakeFrame(k, c.min_frame, c.max_frame));
  }
  // With space back, appending resumes and the dataset stays valid.
  r->reset();
  {
    auto w = DatasetWriter::OpenForAppend(tmp.path());
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->Append(MakeRecord(committed, 2), MakeFrame(committed, 10, 20)).ok());
    ASSERT_TRUE((*w)->Close().ok());
  }
  check = CheckDataset(tmp.path());
  ASSERT_TRUE(check.ok());
  EXPECT_TRUE(check->issues.empty());
  EXPECT_EQ(check->frames_ok, committed + 1);
}

INSTANTIATE_TEST_SUITE_P(
    WhereTheLimitHits, DatasetOutOfSpace,
    ::testing::Values(SpaceCase{"segment", uint64_t{1} << 30, 1000, 3000, "segment-000000.bin"},
                      SpaceCase{"index", 4096, 10, 20, "index.bin"}),
    [](const ::testing::TestParamInfo<SpaceCase>& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace soi::dataset
