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

Result<TrackRun> TrackDataset(const dataset::DatasetReader& reader,
                              const OfflineTrackOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  const auto t0 = std::chrono::steady_clock::now();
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

  TrackRun run;
  run.dataset = reader.dir();
  run.families = calib::FiducialFamilies(priors);
  run.merge = options.merge;
  const std::size_t n = reader.frame_count();
  run.frames.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    run.frames[k].record = k;
    run.frames[k].frame_number = reader.record(k).frame_number;
    run.frames[k].live = reader.record(k).detections;
  }

  const fiducial::TrackerOptions to = options.Tracker();
  const int threads = static_cast<int>(std::min<std::size_t>(
      static_cast<std::size_t>(options.threads), std::max<std::size_t>(1, n)));
  std::vector<Worker> workers;
  for (int t = 0; t < threads; ++t) {
    auto tracker = fiducial::FiducialTracker::Create(*map, {}, **camera, to);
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
    FrameDetections& f = run.frames[k];
    auto bytes = reader.ReadFrame(k);
    Status s = bytes.ok() ? w.decoder.Decode(*bytes, &w.gray, dopt) : bytes.status();
    if (s.ok()) s = w.tracker->DetectFullFrame(w.gray, options.decimation, &w.result);
    if (s.ok()) {
      f.offline_ran = true;
      f.offline = w.result.detections;
    } else {
      f.offline_error = fmt::format("record {} (frame {}): {}", k, f.frame_number, s.ToString());
    }
    const std::uint64_t d = ++done;
    if (options.progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(d, n);
    }
    return Status::Ok();
  });

  TrackSummary& s = run.summary;
  s.threads = threads;
  s.frames = static_cast<std::int64_t>(n);
  for (FrameDetections& f : run.frames) {
    f.merged = MergeDetections(f.live, f.offline, f.offline_ran, options.merge);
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
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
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
      const dataset::FiducialDetection& d = m.detection;
      dets.push_back({{"family_id", d.family_id},
                      {"id", d.tag_id},
                      {"source", DetectionSourceName(m.source)},
                      {"corners", d.corners},
                      {"centre", d.centre},
                      {"decision_margin", d.decision_margin}});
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
              {"max_px", a.max_px}}},
            {"seconds", s.seconds},
            {"threads", s.threads}}},
          {"frames", frames}};
}

std::string TrackReportHtml(const TrackRun& run) {
  const TrackSummary& s = run.summary;
  const CornerAgreement& a = s.agreement;
  std::string body = fmt::format(
      "<p>{} frames ({} tracked offline, {} unreadable: live kept), {} threads, {:.1f} s; merge "
      "rule {}.</p>\n<table><tr><th></th><th>live</th><th>offline</th></tr>\n"
      "<tr><td>detections</td><td>{}</td><td>{}</td></tr>\n"
      "<tr><td>frames with a detection</td><td>{}</td><td>{}</td></tr>\n"
      "<tr><td>found by this one only (tracked frames)</td><td>{}</td><td>{}</td></tr>\n"
      "<tr><td>in the merged file</td><td>{}</td><td>{}</td></tr>\n</table>\n"
      "<p>Found by both: {} tags; corner distance live to offline over {} corners: RMS {:.3f} px, "
      "median {:.3f} px, p95 {:.3f} px, max {:.3f} px.</p>\n",
      s.frames, s.frames_tracked, s.frames_failed, s.threads, s.seconds,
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
