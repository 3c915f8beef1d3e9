#include "soi/host/track/offline_tracker.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/common/core/atomic_file.hpp"
#include "soi/common/core/parallel.hpp"
#include "soi/common/core/stats.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/calibration/report.hpp"

namespace soi::track {

namespace {

using Key = std::pair<std::uint16_t, std::uint32_t>;
Key KeyOf(const dataset::FiducialDetection& d) {
  return {d.family_id, d.tag_id};
}

const dataset::FiducialDetection* Find(const std::vector<dataset::FiducialDetection>& v, Key k) {
  for (const dataset::FiducialDetection& d : v)
    if (KeyOf(d) == k) return &d;
  return nullptr;
}

// One worker's detector and buffers (the tracker is bound to one thread).
struct Worker {
  std::unique_ptr<fiducial::FiducialTracker> tracker;
  image::JpegDecoder decoder;
  image::Image gray;
  fiducial::TrackResult result;
};

}  // namespace

const char* DetectionSourceName(DetectionSource source) {
  return source == DetectionSource::kLive ? "live" : "offline";
}

Result<MergeRule> ParseMergeRule(const std::string& name) {
  if (name == "per-tag") return MergeRule::kPerTag;
  if (name == "per-frame") return MergeRule::kPerFrame;
  return InvalidArgument("expected per-tag or per-frame, got " + name);
}

fiducial::TrackerOptions OfflineTrackOptions::Tracker() const {
  fiducial::TrackerOptions to;
  to.min_decision_margin = min_decision_margin;
  to.detector_threads = detector_threads;
  to.refine_edges = refine_edges;
  to.mirrored = mirrored;
  return to;
}

Status OfflineTrackOptions::Validate() const {
  if (threads < 1 || threads > 256) return InvalidArgument("threads: expected 1..256");
  if (!(decimation >= 1 && decimation <= 8)) return InvalidArgument("decimation: expected 1..8");
  if (!std::isfinite(min_decision_margin) || min_decision_margin < 0) {
    return InvalidArgument("min_decision_margin: expected a finite number >= 0");
  }
  if (detector_threads < 1 || detector_threads > 64) {
    return InvalidArgument("detector_threads: expected 1..64");
  }
  return Status::Ok();
}

std::vector<SourcedDetection> MergeDetections(
    const std::vector<dataset::FiducialDetection>& live,
    const std::vector<dataset::FiducialDetection>& offline, bool offline_ran, MergeRule rule) {
  std::vector<SourcedDetection> out;
  if (!offline_ran || (rule == MergeRule::kPerFrame && offline.empty())) {
    for (const auto& d : live) out.push_back({d, DetectionSource::kLive});
    return out;
  }
  for (const auto& d : offline) out.push_back({d, DetectionSource::kOffline});
  if (rule == MergeRule::kPerTag) {
    for (const auto& d : live)
      if (Find(offline, KeyOf(d)) == nullptr) out.push_back({d, DetectionSource::kLive});
  }
  return out;
}

CornerAgreement MeasureAgreement(const std::vector<FrameDetections>& frames) {
  CornerAgreement a;
  for (const FrameDetections& f : frames) {
    if (!f.offline_ran) continue;
    for (const auto& l : f.live) {
      const dataset::FiducialDetection* o = Find(f.offline, KeyOf(l));
      if (o == nullptr) continue;
      ++a.tags;
      for (std::size_t c = 0; c < 4; ++c) {
        const double dx = static_cast<double>(l.corners[2 * c]) - o->corners[2 * c];
        const double dy = static_cast<double>(l.corners[2 * c + 1]) - o->corners[2 * c + 1];
        a.distances_px.push_back(std::hypot(dx, dy));
      }
    }
  }
  double s2 = 0;
  for (double d : a.distances_px) s2 += d * d;
  if (!a.distances_px.empty()) {
    a.rms_px = std::sqrt(s2 / static_cast<double>(a.distances_px.size()));
    a.median_px = Percentile(a.distances_px, 0.5);
    a.p95_px = Percentile(a.distances_px, 0.95);
    a.max_px = *std::max_element(a.distances_px.begin(), a.distances_px.end());
  }
  return a;
}

namespace {
// The metadata's camera and fiducial map, as every worker's tracker needs them.
struct TrackSetup {
  std::unique_ptr<camera::CameraModel> camera;
  std::unique_ptr<fiducial::FiducialMap> map;
  std::vector<std::string> families;
};

Result<TrackSetup> SetUp(const dataset::DatasetReader& reader) {
  const std::string source = (reader.dir() / dataset::kMetadataFileName).string();
  SOI_ASSIGN_OR_RETURN(const camera::CameraSpec spec,
                       camera::CameraSpecFromJson(reader.metadata().camera_intrinsics,
                                                  source + ": camera_intrinsics"));
  auto camera = camera::CreateCameraModel(spec);
  if (!camera.ok()) return camera.status().WithContext(source + ": camera_intrinsics");
  SOI_ASSIGN_OR_RETURN(const std::vector<calib::FiducialPrior> priors,
                       calib::FiducialsFromJson(reader.metadata().fiducials, source));
  std::vector<scene::Fiducial> fiducials;
  for (std::size_t i = 0; i < priors.size(); ++i) {
    scene::Fiducial f;
    if (priors[i].family == scene::TagFamilyName(scene::TagFamily::kTag36h11)) {
      f.family = scene::TagFamily::kTag36h11;
    } else if (priors[i].family == scene::TagFamilyName(scene::TagFamily::kTagStandard41h12)) {
      f.family = scene::TagFamily::kTagStandard41h12;
    } else {
      return ParseError(
          fmt::format("{}: fiducials[{}].family: expected tag36h11 or "
                      "tagStandard41h12, got \"{}\"",
                      source, i, priors[i].family));
    }
    f.id = priors[i].id;
    f.size = priors[i].size;
    f.pose = priors[i].T_world_tag;
    fiducials.push_back(f);
  }
  auto map = fiducial::FiducialMap::FromFiducials(fiducials);
  if (!map.ok()) return map.status().WithContext(source + ": fiducials");
  TrackSetup out;
  out.camera = std::move(*camera);
  out.map = std::make_unique<fiducial::FiducialMap>(std::move(*map));
  out.families = calib::FiducialFamilies(priors);
  return out;
}
}  // namespace

Result<std::vector<FrameDetections>> DetectRecords(const dataset::DatasetReader& reader,
                                                   const OfflineTrackOptions& options,
                                                   std::size_t begin, std::size_t end,
                                                   int* threads_used) {
  SOI_RETURN_IF_ERROR(options.Validate());
  const std::size_t count = reader.frame_count();
  if (begin > end || end > count) {
    return InvalidArgument(fmt::format("records {}:{}: expected a range within 0:{} ({})", begin,
                                       end, count, reader.dir().string()));
  }
  SOI_ASSIGN_OR_RETURN(TrackSetup setup, SetUp(reader));
  const std::size_t n = end - begin;
  std::vector<FrameDetections> frames(n);
  for (std::size_t k = 0; k < n; ++k) {
    frames[k].record = begin + k;
    frames[k].frame_number = reader.record(begin + k).frame_number;
    frames[k].live = reader.record(begin + k).detections;
  }
  const fiducial::TrackerOptions to = options.Tracker();
  const int threads = static_cast<int>(std::min<std::size_t>(
      static_cast<std::size_t>(options.threads), std::max<std::size_t>(1, n)));
  if (threads_used != nullptr) *threads_used = threads;
  std::vector<Worker> workers;
  for (int t = 0; t < threads; ++t) {
    auto tracker = fiducial::FiducialTracker::Create(*setup.map, {}, *setup.camera, to);
    if (!tracker.ok()) return tracker.status();
    auto decoder = image::JpegDecoder::Create();
    if (!decoder.ok()) return decoder.status();
    workers.push_back({std::move(*tracker), std::move(*decoder), {}, {}});
  }
  std::atomic<std::uint64_t> done{0};
  std::mutex progress_mutex;
  (void)ParallelFor(n, threads, [&](int worker, std::size_t k) {
    Worker& w = workers[static_cast<std::size_t>(worker)];
    image::JpegDecodeOptions dopt;
    dopt.output = image::JpegDecodeOptions::Output::kGray8;
    FrameDetections& f = frames[k];
    auto bytes = reader.ReadFrame(f.record);
    Status s = bytes.ok() ? w.decoder.Decode(*bytes, &w.gray, dopt) : bytes.status();
    if (s.ok()) s = w.tracker->DetectFullFrame(w.gray, options.decimation, &w.result);
    if (s.ok()) {
      f.offline_ran = true;
      f.offline = w.result.detections;
    } else {
      f.offline_error =
          fmt::format("record {} (frame {}): {}", f.record, f.frame_number, s.ToString());
    }
    const std::uint64_t d = ++done;
    if (options.progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(d, n);
    }
    return Status::Ok();
  });
  return frames;
}

Result<TrackRun> AssembleTrackRun(const dataset::DatasetReader& reader,
                                  std::vector<FrameDetections> frames, MergeRule merge) {
  const std::size_t n = reader.frame_count();
  if (frames.size() != n) {
    return InvalidArgument(fmt::format("{}: {} records have offline results, the dataset has {}",
                                       reader.dir().string(), frames.size(), n));
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (frames[k].record != k || frames[k].frame_number != reader.record(k).frame_number) {
      return InvalidArgument(fmt::format(
          "{}: the offline results' entry {} is record {} (frame {}); the dataset's record {} is "
          "frame {}",
          reader.dir().string(), k, frames[k].record, frames[k].frame_number, k,
          reader.record(k).frame_number));
    }
  }
  TrackRun run;
  run.dataset = reader.dir();
  SOI_ASSIGN_OR_RETURN(run.families, ReadTrackFamilies(reader));
  run.merge = merge;
  run.frames = std::move(frames);
  TrackSummary& s = run.summary;
  s.threads = 0;  // unknown here: the caller that ran the detection says
  s.frames = static_cast<std::int64_t>(n);
  for (FrameDetections& f : run.frames) {
    f.merged = MergeDetections(f.live, f.offline, f.offline_ran, merge);
    s.live_detections += static_cast<std::int64_t>(f.live.size());
    s.offline_detections += static_cast<std::int64_t>(f.offline.size());
    s.frames_with_live += f.live.empty() ? 0 : 1;
    s.frames_with_offline += f.offline.empty() ? 0 : 1;
    if (f.offline_ran) {
      ++s.frames_tracked;
      for (const auto& l : f.live) {
        if (Find(f.offline, KeyOf(l)) != nullptr) {
          ++s.both;
        } else {
          ++s.live_only;
        }
      }
      for (const auto& o : f.offline) s.offline_only += Find(f.live, KeyOf(o)) == nullptr ? 1 : 0;
    } else {
      ++s.frames_failed;
    }
    for (const SourcedDetection& m : f.merged) {
      if (m.source == DetectionSource::kLive) {
        ++s.merged_live;
      } else {
        ++s.merged_offline;
      }
    }
  }
  s.agreement = MeasureAgreement(run.frames);
  return run;
}

Result<TrackRun> TrackDataset(const dataset::DatasetReader& reader,
                              const OfflineTrackOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  int threads = 1;
  SOI_ASSIGN_OR_RETURN(std::vector<FrameDetections> frames,
                       DetectRecords(reader, options, 0, reader.frame_count(), &threads));
  SOI_ASSIGN_OR_RETURN(TrackRun run, AssembleTrackRun(reader, std::move(frames), options.merge));
  run.summary.threads = threads;
  run.summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

Result<std::vector<std::string>> ReadTrackFamilies(const dataset::DatasetReader& reader) {
  const std::string source = (reader.dir() / dataset::kMetadataFileName).string();
  SOI_ASSIGN_OR_RETURN(const std::vector<calib::FiducialPrior> priors,
                       calib::FiducialsFromJson(reader.metadata().fiducials, source));
  return calib::FiducialFamilies(priors);
}

nlohmann::json TrackPartToJson(const dataset::DatasetReader& reader,
                               const std::vector<FrameDetections>& frames, std::size_t begin,
                               std::size_t end, const std::vector<std::string>& families) {
  nlohmann::json records = nlohmann::json::array();
  for (const FrameDetections& f : frames) {
    nlohmann::json offline = nlohmann::json::array();
    for (const auto& d : f.offline) offline.push_back(DetectionToJson(d));
    nlohmann::json r = {{"record", f.record},
                        {"frame", f.frame_number},
                        {"offline_ran", f.offline_ran},
                        {"offline", offline}};
    if (!f.offline_error.empty()) r["error"] = f.offline_error;
    records.push_back(r);
  }
  return {{"format", kPartFormat},
          {"version", kDetectionsVersion},
          {"frame_count", reader.frame_count()},
          {"begin", begin},
          {"end", end},
          {"families", families},
          {"records", records}};
}

Result<std::vector<FrameDetections>> ReadTrackParts(
    const dataset::DatasetReader& reader, const std::vector<std::filesystem::path>& parts) {
  SOI_ASSIGN_OR_RETURN(const std::vector<std::string> families, ReadTrackFamilies(reader));
  const std::size_t n = reader.frame_count();
  std::vector<FrameDetections> frames(n);
  std::vector<std::string> owner(n);  // the part that gave each record
  for (const std::filesystem::path& path : parts) {
    SOI_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(path));
    const std::string src = path.string();
    nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return ParseError(src + ": not a JSON object");
    if (j.value("format", "") != kPartFormat)
      return ParseError(fmt::format("{}: format: expected \"{}\"", src, kPartFormat));
    if (!j.contains("version") || j["version"] != kDetectionsVersion)
      return ParseError(fmt::format("{}: version: expected {}", src, kDetectionsVersion));
    if (!j.contains("frame_count") || j["frame_count"] != n) {
      return ParseError(fmt::format("{}: frame_count: expected {} (the dataset's {})", src, n,
                                    reader.dir().string()));
    }
    if (!j.contains("families") || j["families"] != families)
      return ParseError(src + ": families: not the dataset's fiducial families");
    if (!j.contains("records") || !j["records"].is_array())
      return ParseError(src + ": records: expected a list");
    for (std::size_t i = 0; i < j["records"].size(); ++i) {
      const nlohmann::json& r = j["records"][i];
      const std::string where = fmt::format("{}: records[{}]", src, i);
      if (!r.is_object() || !r.contains("record") || !r["record"].is_number_unsigned() ||
          r["record"].get<std::uint64_t>() >= n)
        return ParseError(where + ".record: expected a record index below " + std::to_string(n));
      const auto k = r["record"].get<std::size_t>();
      if (!owner[k].empty()) {
        return ParseError(fmt::format("{}.record: record {} is in {} too", where, k, owner[k]));
      }
      owner[k] = src;
      FrameDetections& f = frames[k];
      f.record = k;
      f.frame_number = reader.record(k).frame_number;
      f.live = reader.record(k).detections;
      if (!r.contains("frame") || r["frame"] != f.frame_number)
        return ParseError(fmt::format("{}.frame: expected {} (the dataset's record {})", where,
                                      f.frame_number, k));
      if (!r.contains("offline_ran") || !r["offline_ran"].is_boolean())
        return ParseError(where + ".offline_ran: expected true or false");
      f.offline_ran = r["offline_ran"].get<bool>();
      if (r.contains("error") && r["error"].is_string()) f.offline_error = r["error"];
      if (!r.contains("offline") || !r["offline"].is_array() ||
          r["offline"].size() > dataset::kMaxDetections)
        return ParseError(where + ".offline: expected a list of detections");
      for (std::size_t d = 0; d < r["offline"].size(); ++d) {
        SOI_ASSIGN_OR_RETURN(dataset::FiducialDetection det,
                             ParseDetection(r["offline"][d], families.size(),
                                            fmt::format("{}.offline[{}]", where, d)));
        f.offline.push_back(det);
      }
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (owner[k].empty()) {
      std::size_t e = k;
      while (e < n && owner[e].empty()) ++e;
      return NotFound(fmt::format("{}: records {}:{} are in none of the {} parts",
                                  reader.dir().string(), k, e, parts.size()));
    }
  }
  return frames;
}

std::filesystem::path DefaultDetectionsPath(const std::filesystem::path& dataset_dir) {
  return dataset_dir / "detections-offline.json";
}

nlohmann::json TrackRunToJson(const TrackRun& run) {
  const TrackSummary& s = run.summary;
  const CornerAgreement& a = s.agreement;
  nlohmann::json frames = nlohmann::json::array();
  for (const FrameDetections& f : run.frames) {
    nlohmann::json dets = nlohmann::json::array();
    for (const SourcedDetection& m : f.merged) {
      nlohmann::json d = DetectionToJson(m.detection);
      d["source"] = DetectionSourceName(m.source);
      dets.push_back(std::move(d));
    }
    nlohmann::json jf = {{"frame", f.frame_number},      {"record", f.record},
                         {"offline_ran", f.offline_ran}, {"live", f.live.size()},
                         {"offline", f.offline.size()},  {"detections", dets}};
    if (!f.offline_error.empty()) jf["error"] = f.offline_error;
    frames.push_back(jf);
  }
  return {{"format", kDetectionsFormat},
          {"version", kDetectionsVersion},
          {"frame_count", run.frames.size()},
          {"families", run.families},
          {"merge", run.merge == MergeRule::kPerTag ? "per-tag" : "per-frame"},
          {"summary",
           {{"frames", s.frames},
            {"frames_tracked", s.frames_tracked},
            {"frames_failed", s.frames_failed},
            {"live_detections", s.live_detections},
            {"offline_detections", s.offline_detections},
            {"both", s.both},
            {"live_only", s.live_only},
            {"offline_only", s.offline_only},
            {"merged_live", s.merged_live},
            {"merged_offline", s.merged_offline},
            {"frames_with_live", s.frames_with_live},
            {"frames_with_offline", s.frames_with_offline},
            {"agreement",
             {{"tags", a.tags},
              {"corners", a.distances_px.size()},
              {"rms_px", a.rms_px},
              {"median_px", a.median_px},
              {"p95_px", a.p95_px},
              {"max_px", a.max_px}}}}},
          {"frames", frames}};
}

std::string TrackReportHtml(const TrackRun& run) {
  const TrackSummary& s = run.summary;
  const CornerAgreement& a = s.agreement;
  std::string body = fmt::format(
      "<p>{} frames ({} tracked offline, {} unreadable: live kept), {}; merge "
      "rule {}.</p>\n<table><tr><th></th><th>live</th><th>offline</th></tr>\n"
      "<tr><td>detections</td><td>{}</td><td>{}</td></tr>\n"
      "<tr><td>frames with a detection</td><td>{}</td><td>{}</td></tr>\n"
      "<tr><td>found by this one only (tracked frames)</td><td>{}</td><td>{}</td></tr>\n"
      "<tr><td>in the merged file</td><td>{}</td><td>{}</td></tr>\n</table>\n"
      "<p>Found by both: {} tags; corner distance live to offline over {} corners: RMS {:.3f} px, "
      "median {:.3f} px, p95 {:.3f} px, max {:.3f} px.</p>\n",
      s.frames, s.frames_tracked, s.frames_failed,
      s.threads > 0 ? fmt::format("{} threads, {:.1f} s", s.threads, s.seconds)
                    : std::string("assembled from work units (soi batch)"),
      run.merge == MergeRule::kPerTag ? "per tag" : "per frame", s.live_detections,
      s.offline_detections, s.frames_with_live, s.frames_with_offline, s.live_only, s.offline_only,
      s.merged_live, s.merged_offline, a.tags, a.distances_px.size(), a.rms_px, a.median_px,
      a.p95_px, a.max_px);
  body +=
      report::HistogramSvg(a.distances_px, "live against offline corner distance", "px", "corners");
  report::PlotSeries live{"live", "#d04a4a", {}, {}}, offline{"offline", "#4a7bd0", {}, {}};
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    live.x.push_back(static_cast<double>(i));
    live.y.push_back(static_cast<double>(run.frames[i].live.size()));
    offline.x.push_back(static_cast<double>(i));
    offline.y.push_back(static_cast<double>(run.frames[i].offline.size()));
  }
  body += report::LinePlotSvg({live, offline}, "detections per frame along the run", "frame",
                              "detections");
  std::string failed;
  for (const FrameDetections& f : run.frames) {
    if (!f.offline_error.empty())
      failed += "<li>" + report::HtmlEscape(f.offline_error) + "</li>\n";
  }
  if (!failed.empty()) body += "<h2>Frames not tracked offline</h2>\n<ul>\n" + failed + "</ul>\n";
  return report::HtmlPage("Offline tracking", body);
}

}  // namespace soi::track
