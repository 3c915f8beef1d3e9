// Offline tracking on a small rendered dataset: gallery frames ray-traced through the true
// non-telecentric camera, the live detections made by the cart's tracker from its predicted
// patches (as soi-cartd records them), then `TrackDataset` over the whole frames. The offline
// corners are checked against the true corners projected through the camera, the merge rule and
// the detections file round trip, and the calibration loader reads the merged detections.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "calibration_synthetic.hpp"
#include "soi/common/dataset/writer.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/host/calibration/problem.hpp"
#include "soi/host/track/offline_tracker.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::track {
namespace {

namespace fs = std::filesystem;
using calib::Vec2d;
using calib::Vec3d;

struct Rendered {
  fs::path dir;
  std::vector<geom::SE3d> poses;
  scene::Scene scene;
};

// Writes the dataset once for the suite (rendering dominates the test's time).
const Rendered& Dataset() {
  static const Rendered r = [] {
    Rendered out;
    calib::testing::SyntheticOptions o;
    o.scene_file = std::string(SOI_SCENES_DIR) + "/gallery.yaml";
    o.true_camera = calib::testing::TrueNonTelecentricCamera();
    o.frames = 3;
    o.step_m = 1.0;
    o.line_spacing_m = 1.5;
    o.pixel_sigma = 0;
    auto d = calib::testing::MakeSynthetic(o);
    EXPECT_TRUE(d.ok());
    out.poses = d->true_poses;
    out.scene = scene::LoadScene(o.scene_file).value();
    auto renderer = sim::SceneRenderer::Create(out.scene).value();
    auto cam = camera::CreateCameraModel(o.true_camera).value();
    auto map = fiducial::FiducialMap::FromScene(out.scene).value();
    const scene::FloorPlan plan(out.scene);
    auto tracker = fiducial::FiducialTracker::Create(map, plan.walls(), *cam).value();

    dataset::Metadata md;
    md.software_version = "track test";
    const camera::CameraSpec& spec = o.true_camera;
    md.camera_intrinsics = {{"model", spec.model},
                            {"width", spec.width},
                            {"height", spec.height},
                            {"parameters", spec.parameters}};
    md.fiducials = nlohmann::json::array();
    for (const scene::Fiducial& f : out.scene.fiducials) {
      const Vec3d p = f.pose.translation();
      const auto& q = f.pose.rotation();
      md.fiducials.push_back({{"family", scene::TagFamilyName(f.family)},
                              {"id", f.id},
                              {"size", f.size},
                              {"position", {p.x(), p.y(), p.z()}},
                              {"quaternion", {q.w(), q.x(), q.y(), q.z()}}});
    }
    out.dir = fs::path(::testing::TempDir()) / "track_offline_dataset";
    fs::remove_all(out.dir);
    auto writer = dataset::DatasetWriter::Create(out.dir, md).value();
    auto encoder = image::JpegEncoder::Create().value();
    for (std::size_t i = 0; i < out.poses.size(); ++i) {
      sim::RenderOptions ro;
      ro.samples_per_pixel = 1;
      ro.threads = 2;
      sim::RenderedFrame frame;
      EXPECT_TRUE(renderer->Render(*cam, out.poses[i], ro, &frame).ok());
      fiducial::PosePrior prior;
      prior.T_world_camera = out.poses[i];
      fiducial::TrackResult live;
      EXPECT_TRUE(tracker->TrackPredicted(frame.rgb, prior, &live).ok());
      dataset::FrameRecord rec;
      rec.frame_number = i;
      rec.capture_time_ns = static_cast<std::int64_t>(i) * 100000000;
      const Vec3d t = out.poses[i].translation();
      const auto& q = out.poses[i].rotation();
      rec.position = {t.x(), t.y(), t.z()};
      rec.orientation = {q.w(), q.x(), q.y(), q.z()};
      rec.detections = live.detections;
      image::JpegEncodeOptions eo;
      eo.quality = 95;
      std::vector<std::uint8_t> jpeg;
      EXPECT_TRUE(encoder.EncodeTo(frame.rgb, eo, &jpeg).ok());
      EXPECT_TRUE(writer->Append(rec, jpeg).ok());
    }
    EXPECT_TRUE(writer->Close().ok());
    return out;
  }();
  return r;
}

// RMS and worst distance of detections' corners from the true corners.
struct Truth {
  double rms = 0, worst = 0;
  int corners = 0;
};
Truth AgainstTruth(const std::vector<dataset::FiducialDetection>& dets, const geom::SE3d& pose,
                   const scene::Scene& scene, const camera::CameraModel& cam) {
  double s2 = 0;
  Truth t;
  for (const auto& d : dets) {
    for (const scene::Fiducial& f : scene.fiducials) {
      if (static_cast<std::uint32_t>(f.id) != d.tag_id) continue;
      for (int c = 0; c < 4; ++c) {
        Vec2d px;
        if (!cam.Project(pose.inverse() * (f.pose * calib::CornerInTag(c, f.size)), &px)) continue;
        const double e = (px - Vec2d(d.corners[static_cast<std::size_t>(2 * c)],
                                     d.corners[static_cast<std::size_t>(2 * c + 1)]))
                             .norm();
        s2 += e * e;
        t.worst = std::max(t.worst, e);
        ++t.corners;
      }
    }
  }
  t.rms = t.corners > 0 ? std::sqrt(s2 / t.corners) : 0;
  return t;
}

TEST(OfflineTrack, RedetectsEveryFrameNearTheTruthAndMergesPerTag) {
  const Rendered& r = Dataset();
  auto reader = dataset::DatasetReader::Open(r.dir);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  OfflineTrackOptions o;
  o.threads = 2;
  std::uint64_t last = 0;
  o.progress = [&](std::uint64_t done, std::uint64_t total) {
    EXPECT_EQ(total, 3u);
    EXPECT_GT(done, last);
    last = done;
  };
  auto run = TrackDataset(**reader, o);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  EXPECT_EQ(last, 3u);
  const TrackSummary& s = run->summary;
  EXPECT_EQ(s.frames, 3);
  EXPECT_EQ(s.frames_tracked, 3);
  EXPECT_EQ(s.frames_failed, 0);
  EXPECT_GE(s.offline_detections, 6);
  EXPECT_GE(s.both, 3);
  auto cam = camera::CreateCameraModel(calib::testing::TrueNonTelecentricCamera()).value();
  Truth live_all, off_all;
  double live2 = 0, off2 = 0;
  for (std::size_t i = 0; i < run->frames.size(); ++i) {
    const FrameDetections& f = run->frames[i];
    const Truth l = AgainstTruth(f.live, r.poses[i], r.scene, *cam);
    const Truth of = AgainstTruth(f.offline, r.poses[i], r.scene, *cam);
    live2 += l.rms * l.rms * l.corners;
    off2 += of.rms * of.rms * of.corners;
    live_all.corners += l.corners;
    off_all.corners += of.corners;
    live_all.worst = std::max(live_all.worst, l.worst);
    off_all.worst = std::max(off_all.worst, of.worst);
    // Per tag: every offline detection is in the merge, and every live one it did not find.
    std::size_t expected = f.offline.size();
    for (const auto& d : f.live) {
      bool found = false;
      for (const auto& e : f.offline) found |= e.tag_id == d.tag_id && e.family_id == d.family_id;
      expected += found ? 0 : 1;
    }
    EXPECT_EQ(f.merged.size(), expected);
  }
  ASSERT_GT(off_all.corners, 0);
  off_all.rms = std::sqrt(off2 / off_all.corners);
  live_all.rms = live_all.corners > 0 ? std::sqrt(live2 / live_all.corners) : 0;
  std::printf(
      "live %lld detections, offline %lld, both %lld; against truth: live %.3f px RMS (worst "
      "%.3f), offline %.3f px RMS (worst %.3f); live to offline %.3f px RMS\n",
      static_cast<long long>(s.live_detections), static_cast<long long>(s.offline_detections),
      static_cast<long long>(s.both), live_all.rms, live_all.worst, off_all.rms, off_all.worst,
      s.agreement.rms_px);
  // The detector fits straight lines to edges the mirror bends: about a pixel, never a tag edge.
  EXPECT_LT(off_all.rms, 1.5);
  EXPECT_LT(off_all.worst, 3.0);
  EXPECT_LT(s.agreement.max_px, 4.0);
  EXPECT_EQ(s.agreement.tags, s.both);

  // The file round trip, and the calibration loader on the merged detections.
  const std::string text = TrackRunToJson(*run).dump();
  auto file = ParseDetectionsFile(text, "detections.json");
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  EXPECT_EQ(file->frame_count, 3u);
  EXPECT_EQ(file->offline, s.merged_offline);
  EXPECT_EQ(file->live, s.merged_live);
  for (const FrameDetections& f : run->frames) {
    ASSERT_EQ(file->by_frame.at(f.frame_number).size(), f.merged.size());
    for (std::size_t k = 0; k < f.merged.size(); ++k)
      EXPECT_EQ(file->by_frame.at(f.frame_number)[k], f.merged[k].detection);
  }
  calib::DatasetLoadOptions lo;
  lo.detections = &file->by_frame;
  auto problem = calib::ProblemFromDataset(**reader, lo);
  ASSERT_TRUE(problem.ok()) << problem.status().ToString();
  EXPECT_EQ(problem->observations.size(),
            static_cast<std::size_t>(4 * (s.merged_live + s.merged_offline)));
  // A file for another dataset (a frame missing) is refused, naming the frame.
  auto other = file->by_frame;
  other.erase(1);
  lo.detections = &other;
  auto refused = calib::ProblemFromDataset(**reader, lo);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("frame 1"), std::string::npos);
  EXPECT_NE(TrackReportHtml(*run).find("<svg"), std::string::npos);
}

TEST(OfflineTrack, MergeRules) {
  dataset::FiducialDetection a, b, c;
  a.tag_id = 1;
  b.tag_id = 2;
  c.tag_id = 1;
  c.corners[0] = 5;
  // Per tag: offline a' (tag 1) replaces live tag 1, live tag 2 is kept.
  auto m = MergeDetections({a, b}, {c}, true, MergeRule::kPerTag);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].source, DetectionSource::kOffline);
  EXPECT_EQ(m[0].detection.corners[0], 5);
  EXPECT_EQ(m[1].source, DetectionSource::kLive);
  EXPECT_EQ(m[1].detection.tag_id, 2u);
  // Per frame: offline replaces all; nothing offline keeps live.
  EXPECT_EQ(MergeDetections({a, b}, {c}, true, MergeRule::kPerFrame).size(), 1u);
  EXPECT_EQ(MergeDetections({a, b}, {}, true, MergeRule::kPerFrame).size(), 2u);
  // Per tag with nothing offline: the live ones stay; a frame offline could not read keeps live.
  EXPECT_EQ(MergeDetections({a, b}, {}, true, MergeRule::kPerTag).size(), 2u);
  EXPECT_EQ(MergeDetections({a}, {c}, false, MergeRule::kPerTag)[0].source, DetectionSource::kLive);
}

TEST(OfflineTrack, BadDetectionsFilesNameTheField) {
  const auto message = [](const std::string& text) {
    auto r = ParseDetectionsFile(text, "d.json");
    EXPECT_FALSE(r.ok()) << text;
    return r.ok() ? std::string() : r.status().message();
  };
  EXPECT_NE(message("{").find("d.json: not JSON"), std::string::npos);
  EXPECT_NE(message(R"({"format":"x"})").find("format"), std::string::npos);
  const std::string head =
      R"({"format":"soi-detections","version":1,"frame_count":1,"families":["tag36h11"],)";
  EXPECT_NE(message(head + R"("frames":[]})").find("frame_count says 1"), std::string::npos);
  EXPECT_NE(message(head + R"("frames":[{"frame":0,"detections":[{"family_id":1}]}]})")
                .find("frames[0].detections[0].family_id"),
            std::string::npos);
  EXPECT_NE(
      message(head +
              R"("frames":[{"frame":0,"detections":[{"family_id":0,"id":3,"corners":[1,2]}]}]})")
          .find("frames[0].detections[0].corners"),
      std::string::npos);
  auto ok = ParseDetectionsFile(
      head + R"("frames":[{"frame":7,"detections":[{"family_id":0,"id":3,"source":"live",)"
             R"("corners":[1,2,3,4,5,6,7,8],"centre":[4,5]}]}]})",
      "d.json");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->by_frame.at(7)[0].corners[7], 8.0f);
  EXPECT_EQ(ok->live, 1);
  OfflineTrackOptions bad;
  bad.threads = 0;
  EXPECT_NE(bad.Validate().message().find("threads"), std::string::npos);
}

}  // namespace
}  // namespace soi::track
