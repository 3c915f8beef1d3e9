// `soi dataset info|check|extract` run as a real process on datasets written here.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dataset_test_util.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/dataset/writer.hpp"

namespace soi::dataset {
namespace {

using testing::MakeFrame;
using testing::MakeMetadata;
using testing::MakeRecord;
using testing::TempDir;

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

CliRun Soi(const std::string& args) {
  CliRun run;
  const std::string cmd = std::string(SOI_CLI_PATH) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return run;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) run.output.append(buf, n);
  const int status = ::pclose(p);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

void Write(const std::filesystem::path& dir, int frames) {
  WriterOptions opt;
  opt.segment_max_bytes = 16 * 1024;
  auto w = DatasetWriter::Create(dir, MakeMetadata(), opt);
  ASSERT_TRUE(w.ok());
  for (int i = 0; i < frames; ++i) {
    const auto n = static_cast<uint64_t>(i);
    ASSERT_TRUE((*w)->Append(MakeRecord(n), MakeFrame(n, 500, 3000)).ok());
  }
  ASSERT_TRUE((*w)->Close().ok());
}

TEST(CliDataset, InfoSummarisesTheDataset) {
  TempDir tmp("cli-info");
  Write(tmp.path(), 20);
  const CliRun r = Soi("dataset info " + Quote(tmp.path().string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("frames:           20"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame numbers:    0 .. 19"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("segment-000001.bin"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("soi-test 0.1.0"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("time span:        0.633 s"), std::string::npos) << r.output;
}

TEST(CliDataset, CheckCleanTornAndRepair) {
  TempDir tmp("cli-check");
  Write(tmp.path(), 10);
  const std::string dir = Quote(tmp.path().string());
  CliRun r = Soi("dataset check " + dir);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("10 of 10 frames ok"), std::string::npos) << r.output;

  {  // a partial record, as a crash mid-write leaves
    std::vector<uint8_t> rec;
    ASSERT_TRUE(EncodeRecord(MakeRecord(10), rec).ok());
    std::ofstream out(tmp.path() / kIndexFileName, std::ios::app | std::ios::binary);
    out.write(reinterpret_cast<const char*>(rec.data()), 100);
  }
  r = Soi("dataset check " + dir);
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_NE(r.output.find("torn tail"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--repair"), std::string::npos) << r.output;

  r = Soi("dataset check --repair " + dir);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("trimmed 100 index bytes"), std::string::npos) << r.output;
  r = Soi("dataset check " + dir);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  // Appending resumes on the repaired dataset.
  auto w = DatasetWriter::OpenForAppend(tmp.path());
  ASSERT_TRUE(w.ok()) << w.status().ToString();
}

TEST(CliDataset, CheckNamesAFlippedByte) {
  TempDir tmp("cli-flip");
  Write(tmp.path(), 8);
  uint64_t at = 0;
  {
    auto r = DatasetReader::Open(tmp.path());
    ASSERT_TRUE(r.ok());
    at = (*r)->entries()[3].index_offset + 16 + 100;  // payload byte 100: position[1]
  }
  {
    std::fstream f(tmp.path() / kIndexFileName, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(at));
    f.put('\x5a');
  }
  const CliRun r = Soi("dataset check --repair " + Quote(tmp.path().string()));
  EXPECT_EQ(r.exit_code, 5) << r.output;
  EXPECT_NE(r.output.find("record 3"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("position[1]"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("byte " + std::to_string(at)), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("7 of 7 frames ok"), std::string::npos) << r.output;
}

TEST(CliDataset, ExtractWritesFramesAndRecords) {
  TempDir tmp("cli-extract");
  Write(tmp.path() / "ds", 12);
  const auto out = tmp.path() / "out";
  const CliRun r = Soi("dataset extract " + Quote((tmp.path() / "ds").string()) + " --out " +
                       Quote(out.string()) + " --frames 3:7");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (uint64_t n = 3; n < 7; ++n) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame-%08llu.jpg", static_cast<unsigned long long>(n));
    std::ifstream f(out / name, std::ios::binary);
    ASSERT_TRUE(f.good()) << name;
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)),
                                     std::istreambuf_iterator<char>());
    EXPECT_EQ(bytes, MakeFrame(n, 500, 3000)) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(out / "frame-00000007.jpg"));
  std::ifstream jf(out / "records.json");
  const auto j = nlohmann::json::parse(jf);
  ASSERT_EQ(j["frames"].size(), 4u);
  const FrameRecord want = MakeRecord(5);
  const auto& rec = j["frames"][2];
  EXPECT_EQ(rec["frame_number"], 5);
  EXPECT_EQ(rec["capture_time_ns"], want.capture_time_ns);
  EXPECT_EQ(rec["encoder_left"], want.encoder_left);
  EXPECT_EQ(rec["detections"].size(), want.detections.size());
  EXPECT_EQ(rec["covariance"][7].get<double>(), want.covariance[7]);
}

TEST(CliDataset, BadPathsAndOptionsFailClearly) {
  TempDir tmp("cli-bad");
  CliRun r = Soi("dataset info " + Quote((tmp.path() / "missing").string()));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("missing"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no such dataset directory"), std::string::npos) << r.output;

  r = Soi("dataset check " + Quote(tmp.path().string()));  // a directory, but no dataset
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("metadata.json"), std::string::npos) << r.output;

  Write(tmp.path() / "v9", 1);
  auto m = MetadataToJson(MakeMetadata());
  m["format_version"] = 9;
  std::ofstream(tmp.path() / "v9" / kMetadataFileName) << m.dump();
  r = Soi("dataset info " + Quote((tmp.path() / "v9").string()));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("format_version 9 is not supported"), std::string::npos) << r.output;

  r = Soi("dataset extract " + Quote(tmp.path().string()));  // --out missing
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
  r = Soi("dataset frobnicate");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  Write(tmp.path() / "ok", 2);
  r = Soi("dataset extract " + Quote((tmp.path() / "ok").string()) + " --out " +
          Quote((tmp.path() / "o").string()) + " --frames x:2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("\"x\" is not a number"), std::string::npos) << r.output;
}

// An unknown command is an error with or without --help (CLI11 answers --help first), with a
// suggestion when one is near; known commands still answer --help.
TEST(CliCommands, UnknownCommandsAreRefusedEvenWithHelp) {
  auto r = Soi("nonexistent --help");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown command 'nonexistent'"), std::string::npos) << r.output;
  r = Soi("datset info x");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("did you mean 'dataset'"), std::string::npos) << r.output;
  r = Soi("dataset frobnicate --help");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("soi dataset: unknown command 'frobnicate'"), std::string::npos)
      << r.output;
  r = Soi("dataset --help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("check"), std::string::npos) << r.output;
  r = Soi("--help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

}  // namespace
}  // namespace soi::dataset
