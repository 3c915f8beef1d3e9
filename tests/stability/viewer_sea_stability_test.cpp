// The viewer on a sea in the cases that go wrong: a viewer far outside the capture hull (clamped
// onto it and flagged, never an error), a viewer that stands still, runs at absurd speed or has
// a non-finite velocity, a budget that holds the root's image alone, and images that cannot be
// loaded (a corrupt blob: the cut never holds it, the view degrades to the images it has, the
// overlay's prefetch statistics name the node, no crash).
#include <gtest/gtest.h>

#include <fstream>
#include <limits>

#include "soi/host/sea/container.hpp"
#include "viewer_sea_fixture.hpp"

namespace soi::viewer {
namespace {

using testing::SeaFixture;

class ViewerSeaStability : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { f_ = testing::MakeSeaFixture("viewer_sea_stability"); }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(f_->dir);
    delete f_;
  }
  static SeaFixture* f_;
};
SeaFixture* ViewerSeaStability::f_ = nullptr;

TEST_F(ViewerSeaStability, FarOutsideTheHullIsClampedAndFlagged) {
  SeaSourceOptions o;
  o.wait_idle_s = 10;
  auto src = SeaViewSource::Open(f_->sea, o);
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  EXPECT_TRUE((*src)->Walkable({1.75, 1.35}));
  EXPECT_FALSE((*src)->Walkable({4.2, 1.0}));   // walkable floor beyond the capture
  EXPECT_FALSE((*src)->Walkable({-1.0, 1.0}));  // outside the building
  for (const geom::Vec2d& p : {geom::Vec2d(4.2, 1.0), geom::Vec2d(-50, 30), geom::Vec2d(1e7, -1e7),
                               geom::Vec2d(2.8 + 1e-9, 2.0 + 1e-9)}) {
    auto view = (*src)->Render(ViewerPose{p.x(), p.y(), 0, -20, 60}, 64, 48, {0.5, 0});
    ASSERT_TRUE(view.ok()) << p.transpose() << ": " << view.status().ToString();
    if ((p - geom::Vec2d(2.8, 2.0)).norm() > 0.1) {
      EXPECT_TRUE(view->clamped) << p.transpose();
      EXPECT_GT(view->clamp_distance_m, 0.5) << p.transpose();
    }
    EXPECT_GE(view->sources, 1);
  }
  // Non-finite or absurd velocities count as standing still or are followed; never an error.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const geom::Vec2d& v : {geom::Vec2d(nan, 0), geom::Vec2d(inf, -inf), geom::Vec2d(1e9, 0)}) {
    auto view = (*src)->Render(ViewerPose{1.75, 1.35, 0, -20, 60}, 64, 48, v);
    ASSERT_TRUE(view.ok()) << view.status().ToString();
    EXPECT_FALSE(view->clamped);
  }
  // Bad poses and sizes are errors, not crashes.
  EXPECT_FALSE((*src)->Render(ViewerPose{nan, 1, 0, 0, 60}, 64, 48).ok());
  EXPECT_FALSE((*src)->Render(ViewerPose{1, 1, 0, 90, 60}, 64, 48).ok());
  EXPECT_FALSE((*src)->Render(ViewerPose{1, 1, 0, 0, 60}, 4, 48).ok());
}

// A budget for the root's image alone: every view comes from the root, at the coarsest level.
TEST_F(ViewerSeaStability, ABudgetForTheRootAloneStillShowsAView) {
  SeaSourceOptions o;
  o.wait_idle_s = 10;
  o.budget_mb = 1.2 * testing::kImageMb;
  auto src = SeaViewSource::Open(f_->sea, o);
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  auto view = (*src)->Render(ViewerPose{1.75, 1.35, 10, -25, 60}, 64, 48, {0.3, 0.1});
  ASSERT_TRUE(view.ok()) << view.status().ToString();
  EXPECT_EQ(view->sources, 1);
  EXPECT_GT(view->covered, 0.5);
  const std::vector<CacheState> states = (*src)->CacheStates();
  EXPECT_EQ(std::count(states.begin(), states.end(), CacheState::kNotLoaded), 23)
      << "the root's image stands for the whole tree";
  EXPECT_LE((*src)->Prefetch()->cached_bytes, (*src)->Prefetch()->budget_bytes);
}

// Corrupt one stored image below the root: its subtree can never be loaded. The walk goes on
// with the images the cut holds, and the load error names the node.
TEST_F(ViewerSeaStability, ACorruptImageIsShownAsMissingWithoutACrash) {
  auto file = sea::SeaFile::Open(f_->sea);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  const sea::SeaDirectory& dir = (*file)->directory();
  std::int32_t victim = sea::kNoNode;
  for (std::int32_t child : dir.node(dir.header().root).tree.children)
    if (child != sea::kNoNode && dir.node(child).blob != sea::kNoNode) victim = child;
  ASSERT_NE(victim, sea::kNoNode);
  const sea::BlobRef blob = dir.blobs().at(static_cast<std::size_t>(dir.node(victim).blob));
  const std::uint32_t lost_image = dir.node(victim).tree.image;
  const std::filesystem::path bad = f_->dir / "corrupt.soi";
  std::filesystem::copy_file(f_->sea, bad, std::filesystem::copy_options::overwrite_existing);
  {
    std::fstream io(bad, std::ios::in | std::ios::out | std::ios::binary);
    io.seekg(static_cast<std::streamoff>(blob.offset + blob.size / 2));
    char c = 0;
    io.read(&c, 1);
    c = static_cast<char>(c ^ 0x5a);
    io.seekp(static_cast<std::streamoff>(blob.offset + blob.size / 2));
    io.write(&c, 1);
  }
  SeaSourceOptions o;
  o.wait_idle_s = 0.3;  // the broken node is retried every second: the cut is never idle for long
  auto src = SeaViewSource::Open(bad, o);
  ASSERT_TRUE(src.ok()) << src.status().ToString();
  const geom::Vec2d at = (*src)->map().capture_points.at(lost_image);
  for (int frame = 0; frame < 3; ++frame) {
    auto view = (*src)->Render(ViewerPose{at.x(), at.y(), 0, -20, 60}, 64, 48);
    ASSERT_TRUE(view.ok()) << view.status().ToString();
    EXPECT_GE(view->sources, 1);
    for (int i = 0; i < view->sources; ++i)
      EXPECT_NE(view->frames[static_cast<std::size_t>(i)], lost_image);
  }
  const std::optional<PrefetchInfo> pf = (*src)->Prefetch();
  ASSERT_TRUE(pf.has_value());
  EXPECT_GT(pf->load_errors, 0u);
  EXPECT_NE(pf->last_error.find(std::to_string(victim)), std::string::npos) << pf->last_error;
  EXPECT_EQ((*src)->CacheStates().at(lost_image), CacheState::kNotLoaded);
}

}  // namespace
}  // namespace soi::viewer
