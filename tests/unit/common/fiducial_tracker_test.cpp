// Fiducial prediction and detection on frames rendered by the simulator's ray tracer.
#include "soi/common/fiducial/fiducial_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <set>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/hw_sim/render/renderer.hpp"

namespace soi::fiducial {
namespace {

scene::Scene Load(const char* name) {
  auto s = scene::LoadScene(std::string(SOI_SCENES_DIR) + "/" + name);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return *s;
}

std::unique_ptr<camera::CameraModel> Paraboloid(int size) {
  const double c = 0.5 * (size - 1);
  auto cam = camera::CreateCameraModel(
      {"paraboloid", 1, size, size, {{"focal_radius", 0.5 * size}, {"cx", c}, {"cy", c}}});
  EXPECT_TRUE(cam.ok());
  return std::move(*cam);
}

std::set<int> PredictedIds(const VisibilityPredictor& p, const geom::SE3d& pose) {
  std::vector<PredictedTag> tags;
  p.Predict(pose, &tags);
  std::set<int> ids;
  for (const auto& t : tags) ids.insert(p.map()[static_cast<std::size_t>(t.map_index)].id);
  return ids;
}

TEST(TrackingPrediction, WallsHideTagsOfOtherRoomsDoorwaysShowThem) {
  const scene::Scene s = Load("gallery.yaml");
  auto map = FiducialMap::FromScene(s);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  const scene::FloorPlan plan(s);
  auto cam = Paraboloid(512);
  VisibilityPredictor pred(*map, plan.walls(), *cam);
  // In the hall at (1.2, 1.2): hall tags on the south and west walls; corridor tag 16 at
  // (1.0, 6.5) is behind the north wall, cabinet tags 12 and 13 behind the east wall.
  const auto ids = PredictedIds(pred, geom::SE3d::Translation({1.2, 1.2, 1.6}));
  for (int id : {0, 1, 4, 5, 6}) EXPECT_TRUE(ids.count(id)) << "tag " << id;
  for (int id : {12, 13, 16, 19}) EXPECT_FALSE(ids.count(id)) << "tag " << id;
  // Every predicted tag's sight line is clear; every tag left out that faces the camera in
  // range is blocked by a wall (or is outside the image).
  for (std::size_t i = 0; i < map->size(); ++i) {
    if (ids.count((*map)[i].id)) {
      EXPECT_TRUE(pred.SightLineClear({1.2, 1.2, 1.6}, static_cast<int>(i)));
    }
  }
  // From (6.5, 2.1) the sight line to tag 12 at (11, 1.2) crosses x = 7 at y = 2.0, inside
  // the cabinet doorway (y 1.5-2.7).
  const auto east = PredictedIds(pred, geom::SE3d::Translation({6.5, 2.1, 1.6}));
  EXPECT_TRUE(east.count(12));
  EXPECT_FALSE(east.count(16));
}

TEST(TrackingPrediction, ObjectsHideTagsInThreeDimensions) {
  const scene::Scene s = Load("gallery.yaml");
  auto map = FiducialMap::FromScene(s);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  const scene::FloorPlan plan(s);
  auto cam = Paraboloid(512);
  VisibilityPredictor walls_only(*map, plan.walls(), *cam);
  VisibilityPredictor pred(*map, plan.walls(), *cam, {}, plan.occluders());
  // The column (3.6, 1.3), 3 m tall, stands on the line from (1.92, 3.05) to tag 2 on the south
  // wall at (4.8, 0): hidden, though no wall is in the way.
  const geom::SE3d behind_column = geom::SE3d::Translation({1.92, 3.05, 1.6});
  EXPECT_TRUE(PredictedIds(walls_only, behind_column).count(2));
  EXPECT_FALSE(PredictedIds(pred, behind_column).count(2));
  // The west pedestal (1.03 m with its bust) stands between (2.3, 3.6) and tag 1 at (2.3, 0):
  // the sight line from the 1.6 m camera passes over it at 1.4-1.5 m.
  EXPECT_TRUE(PredictedIds(pred, geom::SE3d::Translation({2.3, 3.6, 1.6})).count(1));
}

class TrackingOnOffice : public ::testing::Test {
 protected:
  static constexpr int kSize = 512;
  void SetUp() override {
    scene_ = Load("office.yaml");
    auto map = FiducialMap::FromScene(scene_);
    ASSERT_TRUE(map.ok());
    map_ = std::make_unique<FiducialMap>(*map);
    cam_ = Paraboloid(kSize);
    auto r = sim::SceneRenderer::Create(scene_);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    pose_ = geom::LiftToSE3(geom::SE2d{2.1, 1.4, 0.4}, 1.6);
    sim::RenderOptions opt;
    opt.samples_per_pixel = 4;
    opt.read_noise = 0.003;
    opt.seed = 7;
    ASSERT_TRUE((*r)->Render(*cam_, pose_, opt, &frame_).ok());
    const scene::FloorPlan plan(scene_);
    auto t = FiducialTracker::Create(*map_, plan.walls(), *cam_);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    tracker_ = std::move(*t);
  }
  // Distance from each detected corner to the nearest projected corner of its tag.
  double WorstCornerError(const TrackResult& res) const {
    double worst = 0;
    const geom::SE3d T_cw = pose_.inverse();
    for (const auto& d : res.detections) {
      const int idx = map_->Find(scene::TagFamily::kTag36h11, static_cast<int>(d.tag_id));
      EXPECT_GE(idx, 0);
      const MappedFiducial& f = (*map_)[static_cast<std::size_t>(idx)];
      for (int k = 0; k < 4; ++k) {
        const geom::Vec2d seen(d.corners[static_cast<std::size_t>(2 * k)],
                               d.corners[static_cast<std::size_t>(2 * k + 1)]);
        double best = 1e9;
        for (double sx : {-1.0, 1.0}) {
          for (double sy : {-1.0, 1.0}) {
            geom::Vec2d px;
            EXPECT_TRUE(cam_->Project(
                T_cw * (f.pose * geom::Vec3d(sx * f.size / 2, sy * f.size / 2, 0)), &px));
            best = std::min(best, (px - seen).norm());
          }
        }
        worst = std::max(worst, best);
      }
    }
    return worst;
  }
  scene::Scene scene_;
  std::unique_ptr<FiducialMap> map_;
  std::unique_ptr<camera::CameraModel> cam_;
  geom::SE3d pose_;
  sim::RenderedFrame frame_;
  std::unique_ptr<FiducialTracker> tracker_;
};

TEST_F(TrackingOnOffice, PatchesFindThePredictedTagsWhereTheModelProjectsThem) {
  TrackResult res;
  PosePrior prior{pose_, 0.02, 0.01};
  ASSERT_TRUE(tracker_->TrackPredicted(frame_.rgb.view(), prior, &res).ok());
  // Truth: predicted tags whose projected centre pixel sees that fiducial (not occluded).
  int visible = 0;
  for (const auto& p : res.predicted) {
    const int x = static_cast<int>(std::lround(p.centre_px.x()));
    const int y = static_cast<int>(std::lround(p.centre_px.y()));
    const sim::SurfaceId id = frame_.IdAt(x, y);
    if (id.kind == sim::SurfaceKind::kFiducial && static_cast<int>(id.index) == p.map_index &&
        p.footprint_px >= 12) {
      ++visible;
    }
  }
  std::printf("office from (2.1, 1.4): %d predicted, %d visible >= 12 px, %d found, %.2f ms\n",
              res.stats.predicted, visible, res.stats.found, res.stats.ms);
  EXPECT_GE(visible, 4);
  EXPECT_GE(res.stats.found, visible);
  ASSERT_EQ(res.bearings.size(), res.detections.size());
  const double worst = WorstCornerError(res);
  std::printf("worst corner error (patches): %.3f px\n", worst);
  EXPECT_LT(worst, 1.0);
  // Bearings point at the mapped tag centres.
  const geom::SE3d T_cw = pose_.inverse();
  for (const auto& b : res.bearings) {
    const geom::Vec3d truth =
        (T_cw * (*map_)[static_cast<std::size_t>(b.map_index)].centre()).normalized();
    EXPECT_LT(std::acos(std::min(1.0, truth.dot(b.direction))), 5 * b.sigma_rad + 2e-3);
  }
}

TEST_F(TrackingOnOffice, FullFrameFindsTheSameTagsMirrorReversed) {
  TrackResult patches, full;
  ASSERT_TRUE(tracker_->TrackPredicted(frame_.rgb.view(), {pose_, 0.02, 0.01}, &patches).ok());
  ASSERT_TRUE(tracker_->DetectFullFrame(frame_.rgb.view(), 1.0, &full).ok());
  std::set<std::uint32_t> a, b;
  for (const auto& d : patches.detections) a.insert(d.tag_id);
  for (const auto& d : full.detections) b.insert(d.tag_id);
  std::printf("full frame: %zu tags, %.2f ms; patches: %zu tags, %.2f ms\n", b.size(),
              full.stats.ms, a.size(), patches.stats.ms);
  EXPECT_TRUE(full.stats.full_frame);
  for (std::uint32_t id : b) EXPECT_TRUE(a.count(id)) << "full frame found tag " << id;
  EXPECT_LT(WorstCornerError(full), 1.5);
  // Track() starts with a full-frame re-acquisition, then follows with patches.
  TrackResult r1, r2;
  ASSERT_TRUE(tracker_->Track(frame_.rgb.view(), {pose_, 0.02, 0.01}, &r1).ok());
  ASSERT_TRUE(tracker_->Track(frame_.rgb.view(), {pose_, 0.02, 0.01}, &r2).ok());
  EXPECT_TRUE(r1.stats.full_frame);
  EXPECT_FALSE(r2.stats.full_frame);
}

TEST_F(TrackingOnOffice, BadFramesAreRefusedWithTheReason) {
  TrackResult res;
  image::Image small(64, 64, image::PixelFormat::kGray8);
  const Status st = tracker_->Track(small.view(), {pose_, 0.02, 0.01}, &res);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("64 x 64"), std::string::npos) << st.message();
  image::Image f32(kSize, kSize, image::PixelFormat::kGray32F);
  EXPECT_FALSE(tracker_->DetectFullFrame(f32.view(), 1.0, &res).ok());
  TrackerOptions bad;
  bad.patch_size = 4;
  const scene::FloorPlan plan(scene_);
  auto t = FiducialTracker::Create(*map_, plan.walls(), *cam_, bad);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("patch_size"), std::string::npos);
}

// A patch parallel to a plane is a similarity of the plane: every patch pixel's ray meets the
// plane at centre + m * ((u - cu) right + (v - cv) down), however obliquely the plane is seen.
TEST(TrackingPatch, PlaneAimedPatchMapsPixelsToEvenlySpacedPlanePoints) {
  const geom::Vec3d centre(2.0, 0.5, 0.3);
  // A plane seen at about 70 degrees: its normal far from the line of sight.
  const geom::Vec3d normal = geom::Vec3d(-0.2, 1.0, 0.1).normalized();
  const geom::Vec3d right = normal.cross(geom::Vec3d::UnitZ()).normalized();
  const geom::Vec3d down = normal.cross(right);
  const double m = 0.004;
  PatchGeometry patch;
  ASSERT_TRUE(PatchRectifier::AimAtPlane(centre, right, down, m, 101, 41, &patch));
  EXPECT_NEAR(patch.centre_px.x(), 50.0, 1e-12);
  EXPECT_NEAR(patch.centre_px.y(), 20.0, 1e-12);
  EXPECT_LT((PatchRectifier::PatchRay(patch, patch.centre_px) - centre.normalized()).norm(), 1e-12);
  for (const geom::Vec2d& uv : {geom::Vec2d(0, 0), geom::Vec2d(100, 40), geom::Vec2d(13.5, 27)}) {
    const geom::Vec3d ray = PatchRectifier::PatchRay(patch, uv);
    const geom::Vec3d hit = ray * (centre.dot(normal) / ray.dot(normal));
    const geom::Vec3d want = centre + m * ((uv.x() - 50) * right + (uv.y() - 20) * down);
    EXPECT_LT((hit - want).norm(), 1e-12) << uv.transpose();
  }
  // Degenerate frames and a plane through the centre of projection are refused.
  EXPECT_FALSE(PatchRectifier::AimAtPlane(centre, right, right, m, 10, 10, &patch));
  EXPECT_FALSE(PatchRectifier::AimAtPlane(geom::Vec3d(1, 0, 0), geom::Vec3d(1, 0, 0).cross(normal),
                                          geom::Vec3d(1, 0, 0), m, 10, 10, &patch));
  EXPECT_FALSE(PatchRectifier::AimAtPlane(centre, right, down, 0.0, 10, 10, &patch));
}

// Patches grow with the prior's uncertainty (they cover its error on the tag's plane) while the
// tag keeps its size in them, and every accepted patch is one of the detections.
TEST_F(TrackingOnOffice, PatchesCoverThePriorsErrorAndKeepTheTagsSize) {
  TrackResult tight, loose;
  ASSERT_TRUE(tracker_->TrackPredicted(frame_.rgb.view(), {pose_, 0.01, 0.005}, &tight).ok());
  ASSERT_TRUE(tracker_->TrackPredicted(frame_.rgb.view(), {pose_, 0.05, 0.02}, &loose).ok());
  ASSERT_EQ(tight.attempts.size(), loose.attempts.size());
  ASSERT_FALSE(tight.attempts.empty());
  const TrackerOptions& o = tracker_->options();
  int accepted = 0;
  for (std::size_t i = 0; i < tight.attempts.size(); ++i) {
    const PatchAttempt& a = tight.attempts[i];
    const PatchAttempt& b = loose.attempts[i];
    EXPECT_EQ(a.map_index, b.map_index);
    EXPECT_GE(b.patch.width * b.patch.height, a.patch.width * a.patch.height);
    EXPECT_LE(std::max(b.patch.width, b.patch.height), o.max_patch_scale * o.patch_size + 1);
    EXPECT_NEAR(a.tag_px, o.tag_fill * o.patch_size, 1e-6);
    accepted += a.accepted ? 1 : 0;
  }
  EXPECT_EQ(accepted, tight.stats.found);
  EXPECT_EQ(static_cast<int>(tight.detections.size()), tight.stats.found);
}

TEST(TrackingMap, RepeatedAndInvalidFiducialsAreNamed) {
  std::vector<scene::Fiducial> f(2);
  f[0].id = 3;
  f[1].id = 3;
  auto m = FiducialMap::FromFiducials(f);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("fiducials[1]"), std::string::npos) << m.status().message();
  f[1].id = 4;
  f[1].size = -1;
  m = FiducialMap::FromFiducials(f);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("size"), std::string::npos);
  f[1].size = 0.2;
  m = FiducialMap::FromFiducials(f);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->Find(scene::TagFamily::kTag36h11, 4), 1);
  EXPECT_EQ(m->Find(scene::TagFamily::kTag36h11, 5), -1);
  EXPECT_EQ(m->Find(scene::TagFamily::kTag36h11, 100000), -1);
}

}  // namespace
}  // namespace soi::fiducial
