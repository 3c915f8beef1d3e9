// `soi track DIR [-o FILE] [--threads N]`: the fiducials of every frame detected again at full
// quality and merged with the live detections (docs/tracking-offline.md); `soi bundle` and
// `soi calibrate` read the file with --detections offline.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.hpp"
#include "soi/common/core/progress.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/host/calibration/report.hpp"
#include "soi/host/track/offline_tracker.hpp"

namespace soi::cli {
namespace {

struct TrackArgs {
  std::string dir, out, merge = "per-tag", records, part;
  std::vector<std::string> from_parts;
  int threads = 2;
  double decimation = 1.0;
  float min_margin = 25.0f;
};

constexpr const char* kCommand = "track";  // Fail's prefix: "soi track: ..."

void RunTrack(const TrackArgs& a) {
  track::OfflineTrackOptions o;
  o.threads = a.threads;
  o.decimation = a.decimation;
  o.min_decision_margin = a.min_margin;
  auto merge = track::ParseMergeRule(a.merge);
  if (!merge.ok()) Fail(kCommand, kExitUsage, "--merge: " + merge.status().message());
  o.merge = *merge;
  if (const Status s = o.Validate(); !s.ok()) Fail(kCommand, kExitUsage, s.message());
  auto reader = dataset::DatasetReader::Open(a.dir);
  if (!reader.ok())
    Fail(kCommand, kExitCannotOpen, "cannot open " + a.dir + ": " + reader.status().ToString());
  const std::filesystem::path out =
      a.out.empty() ? track::DefaultDetectionsPath(a.dir) : std::filesystem::path(a.out);
  const std::size_t n = (*reader)->frame_count();
  if (!a.part.empty()) {  // one work unit: records [begin, end) to a part file
    if (a.records.empty()) Fail(kCommand, kExitUsage, "--part needs --records BEGIN:END");
    const auto [begin, end] = ParseIndexRange(kCommand, "--records", a.records, n);
    ProgressReporter progress("track records",
                              static_cast<std::int64_t>(end > begin ? end - begin : 0));
    o.progress = [&](std::uint64_t done, std::uint64_t) {
      progress.Set(static_cast<std::int64_t>(done));
    };
    auto frames = track::DetectRecords(**reader, o, begin, end);
    progress.Finish();
    if (!frames.ok()) Fail(kCommand, ExitCodeFor(frames.status()), frames.status().ToString());
    // The families as the full run's file names them: the part is read back against them.
    auto families = track::ReadTrackFamilies(**reader);
    if (!families.ok()) Fail(kCommand, kExitCannotOpen, families.status().ToString());
    const std::string text =
        track::TrackPartToJson(**reader, *frames, begin, end, *families).dump(1) + "\n";
    if (const Status w = report::WriteTextFile(a.part, text); !w.ok())
      Fail(kCommand, kExitOutputError, w.ToString());
    std::printf("records %zu:%zu of %zu -> %s\n", begin, end, n, a.part.c_str());
    return;
  }
  Result<track::TrackRun> run = Internal("track: no run");
  if (!a.from_parts.empty()) {  // the work units' parts assembled into the run's file
    std::vector<std::filesystem::path> parts(a.from_parts.begin(), a.from_parts.end());
    auto frames = track::ReadTrackParts(**reader, parts);
    if (!frames.ok()) Fail(kCommand, ExitCodeFor(frames.status()), frames.status().ToString());
    run = track::AssembleTrackRun(**reader, std::move(*frames), o.merge);
  } else {
    ProgressReporter progress("track", static_cast<std::int64_t>(n));
    o.progress = [&](std::uint64_t done, std::uint64_t) {
      progress.Set(static_cast<std::int64_t>(done));
    };
    run = track::TrackDataset(**reader, o);
    progress.Finish();
  }
  if (!run.ok()) Fail(kCommand, kExitCannotOpen, run.status().ToString());
  const track::TrackSummary& s = run->summary;
  const track::CornerAgreement& ag = s.agreement;
  std::printf(
      "frames %lld (tracked %lld, unreadable %lld), %d threads, %.1f s\n"
      "detections: live %lld, offline %lld; both %lld, live only %lld, offline only %lld\n"
      "frames with a detection: live %lld, offline %lld\n"
      "corner agreement over %zu corners of %d tags: RMS %.3f px, median %.3f px, p95 %.3f px, "
      "max %.3f px\n"
      "merged (%s): %lld offline + %lld live\n",
      static_cast<long long>(s.frames), static_cast<long long>(s.frames_tracked),
      static_cast<long long>(s.frames_failed), s.threads, s.seconds,
      static_cast<long long>(s.live_detections), static_cast<long long>(s.offline_detections),
      static_cast<long long>(s.both), static_cast<long long>(s.live_only),
      static_cast<long long>(s.offline_only), static_cast<long long>(s.frames_with_live),
      static_cast<long long>(s.frames_with_offline), ag.distances_px.size(), ag.tags, ag.rms_px,
      ag.median_px, ag.p95_px, ag.max_px, a.merge.c_str(), static_cast<long long>(s.merged_offline),
      static_cast<long long>(s.merged_live));
  std::error_code ec;
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path(), ec);
  std::filesystem::path html = out;
  html.replace_extension(".html");
  for (const auto& [path, text] : {std::pair{out, track::TrackRunToJson(*run).dump(1) + "\n"},
                                   std::pair{html, track::TrackReportHtml(*run)}}) {
    if (const Status w = report::WriteTextFile(path, text); !w.ok())
      Fail(kCommand, kExitOutputError, w.ToString());
  }
  std::printf("wrote %s and %s\n", out.string().c_str(), html.string().c_str());
}

}  // namespace

void RegisterTrackCommands(CLI::App& app) {
  auto a = std::make_shared<TrackArgs>();
  CLI::App* t = app.add_subcommand(
      "track",
      "Detect the fiducials of every frame again at full quality, merged with the live ones");
  t->add_option("dir", a->dir, "Dataset directory")->required();
  t->add_option("-o,--out", a->out,
                "Detections file (default DIR/detections-offline.json; a .html report beside it)");
  t->add_option("--threads", a->threads, "Worker threads (frames in parallel)")
      ->check(CLI::Range(1, 256));
  t->add_option("--decimation", a->decimation, "Detector decimation (1: full quality)")
      ->check(CLI::Range(1.0, 8.0));
  t->add_option("--min-margin", a->min_margin, "Least decision margin accepted")
      ->check(CLI::NonNegativeNumber);
  t->add_option("--merge", a->merge, "per-tag (default) or per-frame");
  t->add_option("--records", a->records,
                "BEGIN:END: only these record indices (with --part: one work unit of soi batch)");
  t->add_option("--part", a->part, "write the offline results of --records to this part file");
  t->add_option("--from-parts", a->from_parts,
                "assemble the detections file from these part files instead of detecting")
      ->excludes("--part");
  t->callback([a] { RunTrack(*a); });
}

}  // namespace soi::cli
