// `soi dataset info DIR`, `soi dataset check DIR [--repair]`,
// `soi dataset extract DIR --out OUTDIR [--frames A:B]`.
#include <fcntl.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/reader.hpp"

namespace soi::cli {
namespace {

using namespace soi::dataset;

constexpr const char* kCommand = "dataset";  // Fail's prefix: "soi dataset: ..."

std::unique_ptr<DatasetReader> OpenOrFail(const std::string& dir) {
  auto r = DatasetReader::Open(dir);
  if (!r.ok())
    Fail(kCommand, kExitCannotOpen, "cannot open dataset " + dir + ": " + r.status().ToString());
  return std::move(r).value();
}

std::string Bytes(uint64_t n) {
  char buf[64];
  if (n >= (uint64_t{1} << 30)) {
    std::snprintf(buf, sizeof(buf), "%.2f GiB", static_cast<double>(n) / (1 << 30));
  } else if (n >= (uint64_t{1} << 20)) {
    std::snprintf(buf, sizeof(buf), "%.2f MiB", static_cast<double>(n) / (1 << 20));
  } else if (n >= 1024) {
    std::snprintf(buf, sizeof(buf), "%.1f KiB", static_cast<double>(n) / 1024);
  } else {
    std::snprintf(buf, sizeof(buf), "%" PRIu64 " B", n);
  }
  return buf;
}

std::string Summary(const nlohmann::json& j) {
  if (j.is_null()) return "absent";
  if (j.is_object()) {
    std::string keys;
    for (auto it = j.begin(); it != j.end(); ++it) keys += (keys.empty() ? "" : ", ") + it.key();
    return "object with " + std::to_string(j.size()) + " keys" +
           (keys.empty() ? "" : " (" + keys + ")");
  }
  if (j.is_array()) return "list of " + std::to_string(j.size()) + " entries";
  return j.dump();
}

void RunInfo(const std::string& dir) {
  auto r = OpenOrFail(dir);
  const Metadata& m = r->metadata();
  std::printf("dataset:          %s\n", dir.c_str());
  std::printf("format version:   %d\n", m.format_version);
  std::printf("software version: %s\n", m.software_version.c_str());
  std::printf("frames:           %zu\n", r->frame_count());
  if (r->frame_count() > 0) {
    const FrameRecord& a = r->record(0);
    const FrameRecord& b = r->record(r->frame_count() - 1);
    const double span = static_cast<double>(b.capture_time_ns - a.capture_time_ns) * 1e-9;
    std::printf("frame numbers:    %" PRIu64 " .. %" PRIu64 "\n", a.frame_number, b.frame_number);
    std::printf("time span:        %.3f s (capture clock %" PRId64 " .. %" PRId64 " ns)", span,
                a.capture_time_ns, b.capture_time_ns);
    if (span > 0 && r->frame_count() > 1) {
      std::printf(", %.2f frames/s", static_cast<double>(r->frame_count() - 1) / span);
    }
    std::printf("\n");
  }
  uint64_t total = 0, referenced = 0;
  for (const SegmentInfo& s : r->segments()) {
    total += s.file_size;
    referenced += s.referenced_bytes;
  }
  std::printf("segments:         %zu, %s (%s in frames)\n", r->segments().size(),
              Bytes(total).c_str(), Bytes(referenced).c_str());
  for (const SegmentInfo& s : r->segments()) {
    std::printf("  %s  %s  %" PRIu64 " frames%s\n", SegmentFileName(s.id).c_str(),
                Bytes(s.file_size).c_str(), s.frames, s.present ? "" : "  (missing)");
  }
  std::printf("index:            %s\n", Bytes(r->index_size()).c_str());
  std::printf("camera intrinsics: %s\n", Summary(m.camera_intrinsics).c_str());
  std::printf("floor plan:       %s\n", Summary(m.floor_plan).c_str());
  std::printf("fiducials:        %s\n", Summary(m.fiducials).c_str());
  std::printf("config:           %s\n", Summary(m.config).c_str());
  if (!r->issues().empty()) {
    std::printf("issues:           %zu found while opening; run `soi dataset check %s`\n",
                r->issues().size(), dir.c_str());
  }
}

void RunCheck(const std::string& dir, bool repair) {
  {
    auto probe = DatasetReader::Open(dir);
    if (!probe.ok()) {
      Fail(kCommand, kExitCannotOpen,
           "cannot open dataset " + dir + ": " + probe.status().ToString());
    }
    // The reporter needs the total up front.
    ProgressReporter progress("check", static_cast<int64_t>((*probe)->frame_count()));
    probe->reset();
    const ProgressFn on_progress = [&progress](uint64_t done, uint64_t) {
      progress.Set(static_cast<int64_t>(done));
    };
    CheckReport report;
    std::optional<RepairReport> repaired;
    if (repair) {
      auto rep = RepairDataset(dir, on_progress);
      if (!rep.ok())
        Fail(kCommand, kExitCannotOpen, "repair of " + dir + " failed: " + rep.status().ToString());
      report = rep->before;
      repaired = std::move(rep).value();
    } else {
      auto chk = CheckDataset(dir, on_progress);
      if (!chk.ok())
        Fail(kCommand, kExitCannotOpen, "check of " + dir + " failed: " + chk.status().ToString());
      report = std::move(chk).value();
    }
    progress.Finish();

    for (const Issue& is : report.issues) {
      std::printf("%s: %s\n", IssueKindName(is.kind), is.message.c_str());
    }
    std::printf("%" PRIu64 " records, %" PRIu64 " of %" PRIu64 " frames ok (%s checked)\n",
                report.records_seen, report.frames_ok, report.frames_checked,
                Bytes(report.frame_bytes_checked).c_str());
    if (repaired) {
      std::printf("repair: trimmed %" PRIu64 " index bytes, %" PRIu64 " segment bytes, %" PRIu64
                  " records whose frames were not durable",
                  repaired->index_bytes_trimmed, repaired->segment_bytes_trimmed,
                  repaired->records_trimmed);
      std::printf(", removed %zu segments\n", repaired->segments_removed.size());
    }
    if (report.has_corruption()) {
      Fail(kCommand, kExitCorrupt,
           dir + ": corrupt records or frames (listed above)" +
               std::string(repair ? "; --repair trims only a torn tail" : ""));
    }
    if (report.has_torn_tail() && !repair) {
      Fail(kCommand, kExitTornTail,
           dir + ": torn tail at index byte " + std::to_string(report.torn_tail_offset) +
               "; run `soi dataset check --repair " + dir + "` to trim it");
    }
    std::printf("%s: ok\n", dir.c_str());
  }
}

nlohmann::json RecordJson(const FrameRecord& r) {
  nlohmann::json j;
  j["frame_number"] = r.frame_number;
  j["capture_time_ns"] = r.capture_time_ns;
  j["exposure_us"] = r.exposure_us;
  j["gain"] = r.gain;
  j["flags"] = r.flags;
  j["few_fiducials"] = (r.flags & kFlagFewFiducials) != 0;
  j["odometry_only"] = (r.flags & kFlagOdometryOnly) != 0;
  j["dropped_predecessor"] = (r.flags & kFlagDroppedPredecessor) != 0;
  j["pose_invalid"] = (r.flags & kFlagPoseInvalid) != 0;
  j["segment_id"] = r.segment_id;
  j["segment_offset"] = r.segment_offset;
  j["frame_length"] = r.frame_length;
  j["frame_crc32c"] = r.frame_crc32c;
  j["encoder_left"] = r.encoder_left;
  j["encoder_right"] = r.encoder_right;
  j["odometry"] = {{"x", r.odom_x}, {"y", r.odom_y}, {"theta", r.odom_theta}};
  j["position"] = r.position;
  j["orientation_wxyz"] = r.orientation;
  j["covariance"] = r.covariance;
  nlohmann::json dets = nlohmann::json::array();
  for (const FiducialDetection& d : r.detections) {
    dets.push_back({{"family_id", d.family_id},
                    {"tag_id", d.tag_id},
                    {"corners", d.corners},
                    {"centre", d.centre},
                    {"decision_margin", d.decision_margin}});
  }
  j["detections"] = std::move(dets);
  return j;
}

void RunExtract(const std::string& dir, const std::string& out, const std::string& frames) {
  auto r = OpenOrFail(dir);
  const auto [a, b] = ParseIndexRange(kCommand, "--frames", frames, r->frame_count());
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) Fail(kCommand, kExitOutputError, "cannot create " + out + ": " + ec.message());
  ProgressReporter progress("extract", static_cast<int64_t>(b - a));
  nlohmann::json records = nlohmann::json::array();
  size_t bad = 0;
  for (size_t k = a; k < b; ++k) {
    const FrameRecord& rec = r->record(k);
    auto bytes = r->ReadFrame(k);
    progress.Add();
    if (!bytes.ok()) {
      std::fprintf(stderr, "soi dataset: skipping frame index %zu: %s\n", k,
                   bytes.status().ToString().c_str());
      ++bad;
      continue;
    }
    char name[48];
    std::snprintf(name, sizeof(name), "frame-%08" PRIu64 ".jpg", rec.frame_number);
    const std::filesystem::path path = std::filesystem::path(out) / name;
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(bytes->data()),
            static_cast<std::streamsize>(bytes->size()));
    f.close();
    if (!f) Fail(kCommand, kExitOutputError, "cannot write " + path.string());
    nlohmann::json j = RecordJson(rec);
    j["index"] = k;
    j["file"] = name;
    records.push_back(std::move(j));
  }
  progress.Finish();
  const std::filesystem::path json_path = std::filesystem::path(out) / "records.json";
  std::ofstream jf(json_path, std::ios::trunc);
  jf << nlohmann::json{{"dataset", dir}, {"first_index", a}, {"end_index", b}, {"frames", records}}
            .dump(1)
     << "\n";
  jf.close();
  if (!jf) Fail(kCommand, kExitOutputError, "cannot write " + json_path.string());
  std::printf("extracted %zu frames (indices %zu..%zu) to %s\n", records.size(), a, b, out.c_str());
  if (bad > 0)
    Fail(kCommand, kExitCorrupt, std::to_string(bad) + " frames failed their CRC and were skipped");
}

}  // namespace

void RegisterDatasetCommands(CLI::App& app) {
  CLI::App* ds =
      app.add_subcommand("dataset", "Inspect, verify, repair and extract capture datasets");
  ds->require_subcommand(1);

  auto dir = std::make_shared<std::string>();
  CLI::App* info = ds->add_subcommand("info", "Frame count, time span, segments, sizes, metadata");
  info->add_option("DIR", *dir, "dataset directory")->required();
  info->callback([dir] { RunInfo(*dir); });

  auto repair = std::make_shared<bool>(false);
  CLI::App* check = ds->add_subcommand(
      "check",
      "Verify every record and frame CRC. Exit 0 ok, 3 cannot open, 4 torn tail, 5 corrupt");
  check->add_option("DIR", *dir, "dataset directory")->required();
  check->add_flag("--repair", *repair, "trim a torn tail so that appending can resume");
  check->callback([dir, repair] { RunCheck(*dir, *repair); });

  auto out = std::make_shared<std::string>();
  auto frames = std::make_shared<std::string>();
  CLI::App* extract = ds->add_subcommand("extract", "Write frames as .jpg files plus records.json");
  extract->add_option("DIR", *dir, "dataset directory")->required();
  extract->add_option("--out", *out, "output directory")->required();
  extract->add_option("--frames", *frames, "frame indices A:B (B exclusive; either may be empty)");
  extract->callback([dir, out, frames] { RunExtract(*dir, *out, *frames); });
}

}  // namespace soi::cli
