// The fiducial detector against peer data: libapriltag's own test photographs and reference
// detections (tests/data/apriltag, README.md there). The reference is libapriltag's output at
// decimation 1 with edge refinement off, so these tests check agreement, not accuracy (accuracy
// against true corners: track_offline_test.cpp):
//   - at the offline tracker's settings (OfflineTrackOptions) every reference tag is found;
//   - at the reference's own settings (every decoded tag kept) the corners agree within 0.05 px
//     RMS (the largest difference, 0.14 px, is the JPEG decoder's: see the data's README);
//   - at the live tracker's full-frame decimation (2) the small tags are lost (the count printed).
// The photographs are seen directly (no mirror): the tracker runs with mirrored = false, the one
// setting these tests change from the offline tracker's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/fiducial/fiducial_tracker.hpp"
#include "soi/common/image/jpeg.hpp"
#include "soi/host/track/offline_tracker.hpp"

namespace soi::fiducial {
namespace {

const std::string kDir = SOI_TEST_DATA_DIR "/apriltag/";
const char* const kImages[] = {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c",
                               "34139872896_defdb2f8d9_c"};

struct ReferenceTag {
  int id = 0;
  geom::Vec2d corners[4];
  geom::Vec2d centre() const { return (corners[0] + corners[1] + corners[2] + corners[3]) / 4; }
  double edge_px() const { return (corners[0] - corners[1]).norm(); }
};

std::vector<ReferenceTag> ReadReference(const std::string& path) {
  std::ifstream f(path);
  EXPECT_TRUE(f) << path;
  std::vector<ReferenceTag> out;
  const std::regex number(R"([-+]?[0-9]*\.?[0-9]+)");
  for (std::string line; std::getline(f, line);) {
    std::vector<double> v;
    for (std::sregex_iterator it(line.begin(), line.end(), number), end; it != end; ++it)
      v.push_back(std::stod(it->str()));
    if (v.empty()) continue;
    EXPECT_EQ(v.size(), 9u) << path << ": " << line;
    if (v.size() != 9) continue;
    ReferenceTag t;
    t.id = static_cast<int>(v[0]);
    // libapriltag puts pixel centres at +0.5; the project at integers (FromAprilTag).
    for (int k = 0; k < 4; ++k) t.corners[k] = {v[1 + 2 * k] - 0.5, v[2 + 2 * k] - 0.5};
    out.push_back(t);
  }
  return out;
}

image::Image ReadJpeg(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)),
                                        std::istreambuf_iterator<char>());
  // Luma, as the reference decoded them (an RGB mean moves the corners by a few hundredths).
  auto img = image::DecodeJpeg(bytes, {image::JpegDecodeOptions::Output::kGray8});
  EXPECT_TRUE(img.ok()) << path << ": " << img.status().ToString();
  return img.ok() ? std::move(*img) : image::Image();
}

struct Agreement {
  int reference = 0, found = 0;
  double rms_px = 0, max_px = 0;
  double smallest_missed_px = 0;
};

// Detects every photograph with `options` at `decimation` and matches each reference tag to the
// detection of its id nearest its centre (within 4 px).
Agreement Compare(TrackerOptions options, double decimation) {
  options.mirrored = false;  // photographs, seen directly
  Agreement a;
  double sum2 = 0;
  int corners = 0;
  for (const char* name : kImages) {
    const std::vector<ReferenceTag> ref = ReadReference(kDir + name + ".txt");
    image::Image img = ReadJpeg(kDir + name + ".jpg");
    if (img.width() == 0) continue;
    // The map only names the ids to accept; the poses play no part in full-frame detection.
    std::set<int> ids;
    for (const ReferenceTag& t : ref) ids.insert(t.id);
    std::vector<scene::Fiducial> tags;
    for (int id : ids) {
      scene::Fiducial f;
      f.id = id;
      f.pose = geom::SE3d::Translation({static_cast<double>(id), 0, 1});
      tags.push_back(f);
    }
    auto map = FiducialMap::FromFiducials(tags);
    EXPECT_TRUE(map.ok()) << map.status().ToString();
    camera::CameraSpec spec{"pinhole_radtan",
                            1,
                            img.width(),
                            img.height(),
                            {{"fx", 600},
                             {"fy", 600},
                             {"cx", 0.5 * (img.width() - 1)},
                             {"cy", 0.5 * (img.height() - 1)}}};
    auto cam = camera::CreateCameraModel(spec);
    EXPECT_TRUE(cam.ok()) << cam.status().ToString();
    auto tracker = FiducialTracker::Create(*map, {}, **cam, options);
    EXPECT_TRUE(tracker.ok()) << tracker.status().ToString();
    if (!map.ok() || !cam.ok() || !tracker.ok()) continue;
    TrackResult r;
    const Status s = (*tracker)->DetectFullFrame(img, decimation, &r);
    EXPECT_TRUE(s.ok()) << s.ToString();
    for (const ReferenceTag& t : ref) {
      ++a.reference;
      const dataset::FiducialDetection* best = nullptr;
      double best_d = 4.0;
      for (const dataset::FiducialDetection& d : r.detections) {
        if (static_cast<int>(d.tag_id) != t.id) continue;
        const double dist = (geom::Vec2d(d.centre[0], d.centre[1]) - t.centre()).norm();
        if (dist < best_d) {
          best_d = dist;
          best = &d;
        }
      }
      if (best == nullptr) {
        if (a.smallest_missed_px == 0 || t.edge_px() < a.smallest_missed_px)
          a.smallest_missed_px = t.edge_px();
        continue;
      }
      ++a.found;
      for (int k = 0; k < 4; ++k) {
        const double e =
            (geom::Vec2d(best->corners[2 * k], best->corners[2 * k + 1]) - t.corners[k]).norm();
        sum2 += e * e;
        a.max_px = std::max(a.max_px, e);
        ++corners;
      }
    }
  }
  a.rms_px = corners > 0 ? std::sqrt(sum2 / corners) : 0;
  std::printf(
      "decimation %.0f, refine_edges %d, margin %.0f: %d of %d found, corners %.3f px RMS, "
      "%.3f px max; smallest missed %.1f px\n",
      decimation, options.refine_edges ? 1 : 0, options.min_decision_margin, a.found, a.reference,
      a.rms_px, a.max_px, a.smallest_missed_px);
  return a;
}

TEST(FiducialPeerData, AllReferenceTagsFoundAtTheOfflineTrackersSettings) {
  const track::OfflineTrackOptions offline;
  const Agreement a = Compare(offline.Tracker(), offline.decimation);
  EXPECT_EQ(a.reference, 47);
  EXPECT_EQ(a.found, a.reference) << "smallest missed tag: " << a.smallest_missed_px << " px";
  EXPECT_LT(a.rms_px, 0.05);
}

TEST(FiducialPeerData, CornersAgreeWithTheReferenceAtItsOwnSettings) {
  TrackerOptions reference;
  reference.refine_edges = false;
  reference.min_decision_margin = 0;  // the reference keeps every decoded tag
  const Agreement a = Compare(reference, 1.0);
  EXPECT_EQ(a.found, 47);
  EXPECT_LT(a.rms_px, 0.05);
  EXPECT_LT(a.max_px, 0.2);
}

// The live tracker's settings (refined edges, full frames at decimation 2).
TEST(FiducialPeerData, LiveDecimationLosesTheSmallTags) {
  TrackerOptions live;
  const Agreement a = Compare(live, live.full_frame_decimation);
  EXPECT_GT(a.found, 0);
  EXPECT_LT(a.found, 47);  // why the offline tracker runs at decimation 1
}

}  // namespace
}  // namespace soi::fiducial
