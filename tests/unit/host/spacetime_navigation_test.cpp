// The navigation space of spacetime tetrahedra (Chapter 4) over a rig built in code: camera
// coordinates one unit a camera step, frames at their global times (Eq. 4.1), point location
// that gives a frame itself at its own point and convex weights from the right frames between.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "soi/host/spacetime/navigation.hpp"
#include "spacetime_synthetic.hpp"

namespace soi::spacetime {
namespace {

constexpr double kFps = 25;
const std::vector<double> kOffsets = {0, 0.013, -0.021, 0.007, 0.033};

NavigationSpace Build5(const std::vector<double>& offsets = kOffsets, int frames = 6,
                       const NavigationOptions& o = {}) {
  const Rig rig = testing::ArcRig(5);
  Result<NavigationSpace> s =
      NavigationSpace::Build(rig, std::vector<int>(5, frames), std::vector<double>(5, kFps),
                             testing::Offsets(rig, offsets), o);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(*s);
}

double WeightSum(const nav::Location& l) {
  double s = 0;
  for (int k = 0; k < l.size; ++k) s += l.weights[static_cast<std::size_t>(k)];
  return s;
}

TEST(SpacetimeNavigation, CameraCoordinatesAreCameraSteps) {
  const NavigationSpace s = Build5();
  EXPECT_EQ(s.manifold_dimension(), 1);
  EXPECT_NEAR(s.spacing_deg(), 10.0, 1e-9);
  for (int c = 0; c < 5; ++c) {
    EXPECT_EQ(s.camera_coords(c).y(), 0.0);
    EXPECT_NEAR(std::abs(s.camera_coords(c).x() - s.camera_coords(0).x()), c, 1e-9) << c;
  }
  // Centred on the rig's mean direction; monotone along the arc.
  EXPECT_NEAR(s.camera_coords(2).x(), 0.0, 1e-9);
  for (int c = 1; c < 5; ++c)
    EXPECT_NEAR(s.camera_coords(c).x() - s.camera_coords(c - 1).x(),
                s.camera_coords(1).x() - s.camera_coords(0).x(), 1e-9);
}

// u grows to the right as the rig looks at the target: the renderer's disparity rule (nearer
// points move left when the camera moves right) depends on it.
TEST(SpacetimeNavigation, CameraCoordinatesGrowToTheRight) {
  // cam_04 has the largest azimuth: standing behind the rig, looking at the target along +y,
  // it is the rightmost camera (+x).
  const Rig rig = testing::ArcRig(5);
  ASSERT_GT(rig.cameras[4].position.x(), rig.cameras[0].position.x());
  const NavigationSpace s = Build5();
  EXPECT_GT(s.camera_coords(4).x(), s.camera_coords(0).x());
}

TEST(SpacetimeNavigation, FramesAreAtTheirGlobalTimes) {
  const NavigationSpace s = Build5();
  ASSERT_EQ(s.frame_count(), 30u);
  EXPECT_DOUBLE_EQ(s.time_scale(), kFps);
  std::set<nav::SampleId> ids;
  for (int c = 0; c < 5; ++c)
    for (int k = 0; k < 6; ++k) {
      const nav::SampleId id = s.id_of(c, k);
      ASSERT_NE(id, nav::kNoSample);
      ids.insert(id);
      const FrameRef& f = s.frame(id);
      EXPECT_EQ(f.camera, c);
      EXPECT_EQ(f.index, k);
      EXPECT_NEAR(f.time_s, k / kFps + kOffsets[static_cast<std::size_t>(c)], 1e-12);
      const NavPoint p = s.PointOf(id);
      EXPECT_EQ(p.u, s.camera_coords(c).x());
      EXPECT_EQ(p.time_s, f.time_s);
    }
  EXPECT_EQ(ids.size(), 30u);
  EXPECT_EQ(s.id_of(5, 0), nav::kNoSample);
  EXPECT_EQ(s.id_of(0, 6), nav::kNoSample);
  EXPECT_EQ(s.id_of(-1, 0), nav::kNoSample);
  EXPECT_EQ(s.id_of(0, -1), nav::kNoSample);
  // What every camera filmed: from the latest start to the earliest end.
  EXPECT_NEAR(s.common_begin_s(), 0.033, 1e-12);
  EXPECT_NEAR(s.common_end_s(), 5 / kFps - 0.021, 1e-12);
  EXPECT_GT(s.simplex_count(), 0u);
  EXPECT_TRUE(s.duplicates().empty());
  EXPECT_NE(s.Describe().find("1-D"), std::string::npos) << s.Describe();
  EXPECT_NE(s.Describe().find("30 frames"), std::string::npos) << s.Describe();
}

TEST(SpacetimeNavigation, FramesPerUnitScalesTime) {
  NavigationOptions o;
  o.frames_per_unit = 2;
  const NavigationSpace s = Build5(kOffsets, 6, o);
  EXPECT_DOUBLE_EQ(s.time_scale(), kFps / 2);
}

TEST(SpacetimeNavigation, AFramesOwnPointGivesThatFrame) {
  const NavigationSpace s = Build5();
  for (nav::SampleId id = 0; id < s.frame_count(); ++id) {
    const nav::Location l = s.Locate(s.PointOf(id));
    EXPECT_EQ(l.kind, nav::LocateKind::kOnVertex) << id;
    EXPECT_FALSE(l.clamped) << id;
    EXPECT_DOUBLE_EQ(l.weightOf(id), 1.0) << id;
    EXPECT_EQ(s.Nearest(s.PointOf(id)), id);
  }
}

TEST(SpacetimeNavigation, BetweenTwoCamerasAndTwoFrames) {
  const NavigationSpace s = Build5();
  const double u1 = s.camera_coords(1).x(), u2 = s.camera_coords(2).x();
  for (const double a : {0.2, 0.5, 0.8}) {
    for (const double t : {0.05, 0.1, 0.13}) {
      const NavPoint p{u1 + a * (u2 - u1), 0, t};
      const nav::Location l = s.Locate(p);
      ASSERT_GT(l.size, 0);
      EXPECT_FALSE(l.clamped);
      EXPECT_NEAR(WeightSum(l), 1.0, 1e-12);
      double u = 0, time = 0;
      int positive = 0;
      for (int k = 0; k < l.size; ++k) {
        const double w = l.weights[static_cast<std::size_t>(k)];
        EXPECT_GE(w, 0.0);
        if (w <= 0) continue;
        ++positive;
        const FrameRef& f = s.frame(l.ids[static_cast<std::size_t>(k)]);
        EXPECT_TRUE(f.camera == 1 || f.camera == 2) << "frame of camera " << f.camera;
        u += w * s.camera_coords(f.camera).x();
        time += w * f.time_s;
      }
      EXPECT_GE(positive, 2);
      // The weights reproduce the point (barycentric coordinates).
      EXPECT_NEAR(u, p.u, 1e-9);
      EXPECT_NEAR(time, p.time_s, 1e-9);
    }
  }
}

TEST(SpacetimeNavigation, RefusesInconsistentInput) {
  const Rig rig = testing::ArcRig(3);
  const SyncResult sync = testing::Offsets(rig, {0, 0, 0});
  const std::vector<int> counts(3, 4);
  const std::vector<double> fps(3, kFps);
  EXPECT_EQ(NavigationSpace::Build(rig, {4, 4}, fps, sync).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(NavigationSpace::Build(rig, counts, {kFps}, sync).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(NavigationSpace::Build(rig, counts, fps, testing::Offsets(testing::ArcRig(2), {}))
                .status()
                .code(),
            StatusCode::kInvalidArgument);
  NavigationOptions o;
  o.frames_per_unit = 0;
  EXPECT_EQ(NavigationSpace::Build(rig, counts, fps, sync, o).status().code(),
            StatusCode::kInvalidArgument);
  o = {};
  o.manifold_dimension = 3;
  EXPECT_EQ(NavigationSpace::Build(rig, counts, fps, sync, o).status().code(),
            StatusCode::kInvalidArgument);
  // A camera without frames, or without a rate, by name.
  Result<NavigationSpace> r = NavigationSpace::Build(rig, {4, 0, 4}, fps, sync);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("cam_01"), std::string::npos) << r.status().message();
  r = NavigationSpace::Build(rig, counts, {kFps, kFps, 0}, sync);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("cam_02"), std::string::npos) << r.status().message();
  // A camera standing on the target point.
  Rig on = rig;
  on.cameras[1].position = on.target;
  r = NavigationSpace::Build(on, counts, fps, sync);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("cam_01"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("target"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace soi::spacetime
