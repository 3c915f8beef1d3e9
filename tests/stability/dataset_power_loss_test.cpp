// Power loss and failing calls under the dataset writer, at every operation it makes: the
// simulator's disk (hw_sim PowerLossDisk) cuts the power just before operation k, then leaves
// the files as a disk could afterwards (each write since its file's last sync kept, dropped,
// torn by sectors or zeroed; directory changes since the last directory sync kept as a prefix),
// with several seeds per point. Every frame the writer reported as committed must read back
// bit-exact, RepairDataset (`soi dataset check --repair`) must leave a dataset without a torn
// tail that the next run appends to, and nothing else may be reported damaged. The same sweep
// with one failing call (EIO, ENOSPC) instead of a power cut checks that the writer stays
// consistent. SOI_POWER_LOSS_SEEDS sets the seeds per point (scripts/campaign runs more).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>

#include "dataset_test_util.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/dataset/writer.hpp"
#include "soi/hw_sim/disk/power_loss_disk.hpp"

namespace soi::dataset {
namespace {

namespace fs = std::filesystem;
using sim::DiskFaultPlan;
using sim::PowerLossDisk;
using testing::MakeFrame;
using testing::MakeMetadata;
using testing::MakeRecord;
using testing::TempDir;

constexpr size_t kMinFrame = 200, kMaxFrame = 1500;

int Seeds() {
  const char* s = std::getenv("SOI_POWER_LOSS_SEEDS");
  return s != nullptr && std::atoi(s) > 0 ? std::atoi(s) : 6;
}

WriterOptions Options(FileLayer* files) {
  WriterOptions o;
  o.segment_max_bytes = 3000;     // a new segment every two or three frames
  o.durability.every_frames = 3;  // so that uncommitted frames are in flight at most points
  o.files = files;
  return o;
}

// What the application was told.
struct Told {
  bool opened = false;     // Create or OpenForAppend returned a writer
  uint64_t committed = 0;  // frames the writer reported durable (those before it opened too)
};

// One capture: Create (or OpenForAppend) and `frames` appends from frame `first`, then Close.
// With `retry`, a failed append is tried once more (checking its rollback) and the run goes on
// if that works; else the run stops at the first failure, as the capture pipeline does.
Told WriteRun(const fs::path& dir, FileLayer& files, uint64_t first, uint64_t frames, bool append,
              bool retry = false) {
  Told t;
  auto w = append ? DatasetWriter::OpenForAppend(dir, Options(&files))
                  : DatasetWriter::Create(dir, MakeMetadata(), Options(&files));
  if (!w.ok()) return t;
  t.opened = true;
  t.committed = (*w)->committed_frames();
  for (uint64_t f = first; f < first + frames; ++f) {
    auto once = [&] { return (*w)->Append(MakeRecord(f), MakeFrame(f, kMinFrame, kMaxFrame)); };
    // An append whose own commit failed did append the frame (appended_frames() says so).
    const uint64_t before = (*w)->appended_frames();
    if (!once().ok() && (*w)->appended_frames() == before && !(retry && once().ok())) break;
    t.committed = (*w)->committed_frames();
  }
  if ((*w)->Close().ok()) t.committed = (*w)->appended_frames();
  return t;
}

struct Tally {
  int runs = 0;
  uint64_t committed_checked = 0, lost = 0, uncommitted_recovered = 0;
  int reported_damage = 0;
};

// After the cut: what a restarted cart does (repair, append). Returns what went wrong, empty when
// nothing did; counts into `tally`.
std::string Recover(const fs::path& dir, const Told& told, uint64_t frames_before, Tally& tally) {
  auto opened = DatasetReader::Open(dir);
  if (!opened.ok()) {
    if (std::max(frames_before, told.committed) > 0) {
      return "the dataset no longer opens: " + opened.status().ToString();
    }
    // Nothing was ever committed: a new capture must be able to start here.
    auto w = DatasetWriter::Create(dir, MakeMetadata());
    if (!w.ok()) return "Create after an interrupted Create: " + w.status().ToString();
    return (*w)->Close().ok() ? "" : "closing the new dataset failed";
  }
  opened->reset();
  auto rep = RepairDataset(dir);
  if (!rep.ok()) return "RepairDataset: " + rep.status().ToString();
  auto check = CheckDataset(dir);
  if (!check.ok()) return "CheckDataset after repair: " + check.status().ToString();
  if (check->has_torn_tail() || check->has_corruption()) {
    ++tally.reported_damage;
    std::string what = "after repair the check still reports damage:";
    for (const Issue& is : check->issues) what += " [" + is.message + "]";
    return what;
  }
  auto reader = DatasetReader::Open(dir);
  if (!reader.ok()) return "reopening: " + reader.status().ToString();
  const uint64_t promised = std::max(frames_before, told.committed);
  if ((*reader)->frame_count() < promised) {
    tally.lost += promised - (*reader)->frame_count();
    return "committed " + std::to_string(promised) + " frames, " +
           std::to_string((*reader)->frame_count()) + " read back";
  }
  for (uint64_t k = 0; k < (*reader)->frame_count(); ++k) {
    const FrameRecord& rec = (*reader)->record(k);
    auto bytes = (*reader)->ReadFrame(k);
    const bool good = rec.frame_number == k && testing::SameContent(rec, MakeRecord(k)) &&
                      bytes.ok() && *bytes == MakeFrame(k, kMinFrame, kMaxFrame);
    if (k < promised) {
      ++tally.committed_checked;
      if (!good) {
        ++tally.lost;
        return "committed frame " + std::to_string(k) + " does not read back as written";
      }
    } else if (!good) {
      return "uncommitted frame " + std::to_string(k) + " survived but is wrong";
    } else {
      ++tally.uncommitted_recovered;
    }
  }
  // The next run appends to it and every frame reads back.
  const uint64_t have = (*reader)->frame_count();
  reader->reset();
  const Told next = WriteRun(dir, PosixFileLayer(), have, 2, true);
  if (!next.opened || next.committed != have + 2) return "appending after the repair failed";
  auto again = CheckDataset(dir);
  if (!again.ok() || again->has_corruption() || again->has_torn_tail() ||
      again->frames_ok != have + 2) {
    return "the dataset after the next run does not check clean";
  }
  return "";
}

std::string Context(const PowerLossDisk& disk, uint64_t k, uint64_t seed) {
  std::string s = "cut before operation " + std::to_string(k) + " seed " + std::to_string(seed);
  const auto& log = disk.log();
  for (uint64_t i = k >= 4 ? k - 4 : 0; i < log.size() && i <= k; ++i)
    s += "\n  " + std::to_string(i) + ": " + log[i].ToString();
  return s;
}

void Summarise(const char* what, uint64_t points, const Tally& t) {
  std::printf(
      "%s: %llu operations x %d seeds = %d runs; committed frames checked %llu, lost %llu; "
      "uncommitted frames that survived %llu; damage left after repair %d\n",
      what, static_cast<unsigned long long>(points), Seeds(), t.runs,
      static_cast<unsigned long long>(t.committed_checked), static_cast<unsigned long long>(t.lost),
      static_cast<unsigned long long>(t.uncommitted_recovered), t.reported_damage);
}

// Cuts the power before every operation `write` makes, with every seed, and recovers.
// `prepare` sets up the folder beforehand (through the real file system) and returns the frames
// committed there.
void SweepPowerLoss(const char* what, const std::function<uint64_t(const fs::path&)>& prepare,
                    const std::function<Told(const fs::path&, FileLayer&)>& write) {
  uint64_t points = 0;
  {
    TempDir tmp("power-dry", testing::FastScratchDir());
    prepare(tmp.path());
    PowerLossDisk dry;
    write(tmp.path(), dry);
    points = dry.operations();
  }
  ASSERT_GT(points, 2u);
  Tally tally;
  for (uint64_t k = 0; k <= points; ++k) {
    for (int seed = 0; seed < Seeds(); ++seed) {
      TempDir tmp("power", testing::FastScratchDir());
      const uint64_t before = prepare(tmp.path());
      PowerLossDisk disk(DiskFaultPlan::CutBefore(k, static_cast<uint64_t>(seed)));
      const Told told = write(tmp.path(), disk);
      auto loss = disk.ApplyPowerLoss();
      ASSERT_TRUE(loss.ok()) << loss.status().ToString();
      ++tally.runs;
      const std::string wrong = Recover(tmp.path(), told, before, tally);
      ASSERT_EQ(wrong, "") << Context(disk, k, seed) << "\n  the disk: " << loss->ToString();
    }
  }
  Summarise(what, points, tally);
  EXPECT_EQ(tally.lost, 0u);
}

uint64_t Nothing(const fs::path&) {
  return 0;
}

TEST(DatasetPowerLoss, AtEveryOperationOfANewCaptureLosesNothingCommitted) {
  SweepPowerLoss("new capture", Nothing, [](const fs::path& dir, FileLayer& disk) {
    return WriteRun(dir, disk, 0, 10, false);
  });
}

// Five frames committed by an earlier run, then a resumed run of eight.
uint64_t EarlierRun(const fs::path& dir) {
  const Told t = WriteRun(dir, PosixFileLayer(), 0, 5, false);
  EXPECT_EQ(t.committed, 5u);
  return t.committed;
}

TEST(DatasetPowerLoss, AtEveryOperationOfAResumedCaptureLosesNothingCommitted) {
  SweepPowerLoss("resumed capture", EarlierRun, [](const fs::path& dir, FileLayer& disk) {
    return WriteRun(dir, disk, 5, 8, true);
  });
}

// A capture cut short by a first power loss leaves a torn tail; the power fails again while the
// repair trims it.
TEST(DatasetPowerLoss, DuringTheRepairLosesNothingCommitted) {
  auto torn = [](const fs::path& dir) -> uint64_t {
    const uint64_t before = EarlierRun(dir);
    // Frames 5.. appended but not committed, then the first power loss: the last ones torn.
    PowerLossDisk disk(DiskFaultPlan::CutBefore(1000, 3));
    auto w = DatasetWriter::OpenForAppend(dir, Options(&disk));
    EXPECT_TRUE(w.ok());
    for (uint64_t f = 5; f < 7; ++f)
      EXPECT_TRUE((*w)->Append(MakeRecord(f), MakeFrame(f, kMinFrame, kMaxFrame)).ok());
    EXPECT_TRUE(disk.ApplyPowerLoss().ok());
    w->reset();
    return before;
  };
  SweepPowerLoss("repair", torn, [](const fs::path& dir, FileLayer& disk) {
    (void)RepairDataset(dir, {}, disk);
    return Told{.opened = false, .committed = 0};
  });
}

// One call fails (EIO or ENOSPC) and the disk goes on: the run continues appending, and
// afterwards (no power loss) everything committed is there and the dataset checks clean once
// repaired.
TEST(DatasetFailedCalls, AtEveryOperationLeaveAConsistentDataset) {
  uint64_t points = 0;
  {
    TempDir tmp("fail-dry", testing::FastScratchDir());
    PowerLossDisk dry;
    WriteRun(tmp.path(), dry, 0, 10, false, true);
    points = dry.operations();
  }
  Tally tally;
  for (const int err : {EIO, ENOSPC}) {
    for (uint64_t k = 0; k < points; ++k) {
      TempDir tmp("fail", testing::FastScratchDir());
      PowerLossDisk disk(DiskFaultPlan::FailAt(k, err, k));
      const Told told = WriteRun(tmp.path(), disk, 0, 10, false, true);
      ++tally.runs;
      const std::string wrong = Recover(tmp.path(), told, 0, tally);
      ASSERT_EQ(wrong, "") << std::strerror(err) << " at operation " << k << " ("
                           << disk.log()[k].ToString() << ")";
    }
  }
  Summarise("failing calls", points, tally);
  EXPECT_EQ(tally.lost, 0u);
}

TEST(DatasetPowerLoss, ACreateInterruptedBeforeItsMetadataIsTakenOver) {
  TempDir tmp("interrupted-create", testing::FastScratchDir());
  // The index and segment 0 exist, metadata.json does not: nothing was ever committed.
  {
    PowerLossDisk disk(DiskFaultPlan::CutBefore(4, 1));
    EXPECT_FALSE(DatasetWriter::Create(tmp.path(), MakeMetadata(), Options(&disk)).ok());
    // The cut keeps some prefix of the unsynced directory changes.
    ASSERT_TRUE(disk.ApplyPowerLoss().ok());
  }
  {
    // Whatever the cut kept, the index is there: the takeover is what this test is about.
    std::ofstream(tmp.path() / kIndexFileName, std::ios::app);
  }
  auto w = DatasetWriter::Create(tmp.path(), MakeMetadata());
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  ASSERT_TRUE((*w)->Append(MakeRecord(0), MakeFrame(0, kMinFrame, kMaxFrame)).ok());
  ASSERT_TRUE((*w)->Close().ok());
  // A folder whose index holds records is never taken over, metadata or not.
  fs::remove(tmp.path() / kMetadataFileName);
  auto again = DatasetWriter::Create(tmp.path(), MakeMetadata());
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.status().message().find("already holds a dataset"), std::string::npos);
}

}  // namespace
}  // namespace soi::dataset
