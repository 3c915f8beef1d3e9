// Offline tracking: the fiducials of every frame of a capture dataset detected again at full
// quality (the whole frame, no decimation, the cart's own AprilTag wrapper) in parallel over
// frames, merged with the live detections the dataset's records hold, and the file `soi bundle`
// and `soi calibrate` read them from (docs/tracking-offline.md).
//
// Merge rule (per tag): in a frame the offline pass decoded, a tag it found replaces the live
// detection of that tag; a live detection of a tag it did not find is kept (the live tracker's
// rectified patches read small and oblique tags a full-frame pass can miss, and both detectors
// apply the same decision margin); a frame the offline pass could not read keeps its live
// detections. MergeRule::kPerFrame instead lets the offline detections replace all of a frame's
// live ones when it found any.
//
// TrackDataset is thread-safe for distinct datasets and runs its own workers; the value types
// are not synchronised.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/dataset/record.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/host/track/detections_file.hpp"

namespace soi::track {

enum class DetectionSource { kLive, kOffline };
const char* DetectionSourceName(DetectionSource source);

enum class MergeRule { kPerTag, kPerFrame };
Result<MergeRule> ParseMergeRule(const std::string& name);

struct SourcedDetection {
  dataset::FiducialDetection detection;
  DetectionSource source = DetectionSource::kOffline;
};

struct FrameDetections {
  std::size_t record = 0;  // index into the reader's entries
  std::uint64_t frame_number = 0;
  bool offline_ran = false;   // the frame decoded and the detector ran on it
  std::string offline_error;  // why not, when it did not
  std::vector<dataset::FiducialDetection> live;
  std::vector<dataset::FiducialDetection> offline;
  std::vector<SourcedDetection> merged;
};

// Corner distances between the live and the offline detection of one tag in one frame.
struct CornerAgreement {
  int tags = 0;                      // (frame, tag) pairs found by both
  std::vector<double> distances_px;  // one per corner of those pairs
  double rms_px = 0, median_px = 0, p95_px = 0, max_px = 0;
};

struct TrackSummary {
  std::int64_t frames = 0;
  std::int64_t frames_tracked = 0;  // offline ran
  std::int64_t frames_failed = 0;   // could not be read or decoded (live kept)
  std::int64_t live_detections = 0;
  std::int64_t offline_detections = 0;
  std::int64_t both = 0;          // (frame, tag) found live and offline
  std::int64_t live_only = 0;     // in tracked frames only
  std::int64_t offline_only = 0;  // in tracked frames only
  std::int64_t merged_live = 0;   // merged detections taken from the live records
  std::int64_t merged_offline = 0;
  std::int64_t frames_with_live = 0;     // frames with at least one live detection
  std::int64_t frames_with_offline = 0;  // with at least one offline detection
  CornerAgreement agreement;
  double seconds = 0;
  int threads = 1;
};

struct OfflineTrackOptions {
  int threads = 2;
  double decimation = 1.0;            // 1 = full quality; the cart's live default is 2
  float min_decision_margin = 25.0f;  // the cart tracker's default
  // libapriltag's edge refinement, off: on the rendered gallery frames the unrefined corners are
  // nearer the true ones (0.295 against 0.332 px RMS, worst 0.94 against 1.20 px,
  // OfflineTrack.RedetectsEveryFrameNearTheTruthAndMergesPerTag), and on the AprilTag project's
  // photographs refinement loses a 13 px tag (tests/unit/host/track_peer_data_test.cpp).
  bool refine_edges = false;
  bool mirrored = true;  // catadioptric frames (fiducial::TrackerOptions::mirrored)
  MergeRule merge = MergeRule::kPerTag;
  int detector_threads = 1;  // libapriltag's own threads per worker
  // Called with (frames done, frames) from the workers (serialised).
  std::function<void(std::uint64_t, std::uint64_t)> progress;
  // Ok, or kInvalidArgument naming the field.
  Status Validate() const;
  // The detector settings each worker runs with.
  fiducial::TrackerOptions Tracker() const;
};

struct TrackRun {
  std::filesystem::path dataset;
  std::vector<std::string> families;  // what FiducialDetection::family_id indexes
  std::vector<FrameDetections> frames;
  TrackSummary summary;
  MergeRule merge = MergeRule::kPerTag;
};

// The offline pass alone over records [begin, end) (one work unit of `soi batch track`); errors
// as TrackDataset's, and kInvalidArgument for a range outside the dataset. `threads_used`, when
// given, receives the worker count.
Result<std::vector<FrameDetections>> DetectRecords(const dataset::DatasetReader& reader,
                                                   const OfflineTrackOptions& options,
                                                   std::size_t begin, std::size_t end,
                                                   int* threads_used = nullptr);
// A run from the offline results of every record in order (record k at index k): the merge and
// the summary. The result does not depend on how the records were split into work units.
Result<TrackRun> AssembleTrackRun(const dataset::DatasetReader& reader,
                                  std::vector<FrameDetections> frames, MergeRule merge);

// A work unit's file (`soi track DIR --records A:B --part FILE`): format "soi-detections-part"
// version 1, the dataset's frame count, the range, the families, and per record its frame
// number, whether offline ran (and why not) and the offline detections.
inline constexpr const char* kPartFormat = "soi-detections-part";
nlohmann::json TrackPartToJson(const dataset::DatasetReader& reader,
                               const std::vector<FrameDetections>& frames, std::size_t begin,
                               std::size_t end, const std::vector<std::string>& families);
// The fiducial families of the dataset's map, as the files name them (family_id indexes them).
Result<std::vector<std::string>> ReadTrackFamilies(const dataset::DatasetReader& reader);
// Every record's offline results from parts of one dataset, in record order, with the records'
// live detections. Errors name the part and field, a record two parts give, and the records no
// part gives.
Result<std::vector<FrameDetections>> ReadTrackParts(
    const dataset::DatasetReader& reader, const std::vector<std::filesystem::path>& parts);

// Re-detects every frame of the dataset. The fiducial map and camera come from the metadata
// (errors name metadata.json and the field); a frame that cannot be read or decoded keeps its
// live detections and is counted.
Result<TrackRun> TrackDataset(const dataset::DatasetReader& reader,
                              const OfflineTrackOptions& options = {});

// The merge of one frame (exposed for tests): live and offline by (family_id, tag_id).
std::vector<SourcedDetection> MergeDetections(
    const std::vector<dataset::FiducialDetection>& live,
    const std::vector<dataset::FiducialDetection>& offline, bool offline_ran, MergeRule rule);
// Corner agreement over frames (RMS, median, p95, max) from the (frame, tag) pairs in both.
CornerAgreement MeasureAgreement(const std::vector<FrameDetections>& frames);

// The detections file (docs/tracking-offline.md): format "soi-detections" version 1, the
// dataset's frame count, the families, per frame its number, whether offline ran and the merged
// detections with their source, and the summary. It holds results only (no run time, no thread
// count: those are in the report), so the same inputs give the same bytes however the work was
// split.
nlohmann::json TrackRunToJson(const TrackRun& run);
// The default place of the file in a dataset directory.
std::filesystem::path DefaultDetectionsPath(const std::filesystem::path& dataset_dir);

// A self-contained HTML report: the counts, the corner agreement histogram, detections per frame
// along the run by source.
std::string TrackReportHtml(const TrackRun& run);

}  // namespace soi::track
