// The observation model: corner order, rejected observations, dataset round trip, errors that
// name the field.
#include <gtest/gtest.h>

#include <filesystem>

#include "calibration_synthetic.hpp"
#include "soi/common/camera/camera_spec_json.hpp"
#include "soi/host/calibration/problem.hpp"

namespace soi::calib {
namespace {

TEST(CalibrationProblem, CornersFollowTheDetectorOrder) {
  // (-,-), (+,-), (+,+), (-,+) in the tag frame: counter-clockwise seen from the front.
  EXPECT_TRUE(CornerInTag(0, 0.2).isApprox(Vec3d(-0.1, -0.1, 0)));
  EXPECT_TRUE(CornerInTag(1, 0.2).isApprox(Vec3d(0.1, -0.1, 0)));
  EXPECT_TRUE(CornerInTag(2, 0.2).isApprox(Vec3d(0.1, 0.1, 0)));
  EXPECT_TRUE(CornerInTag(3, 0.2).isApprox(Vec3d(-0.1, 0.1, 0)));
  FiducialPrior f;
  f.size = 0.2;
  f.T_world_tag = TagPoseFromNormal(Vec3d(1, 0, 1), Vec3d(0, 1, 0));
  // A tag on a south wall facing north: x points west (viewer's right), y up.
  EXPECT_TRUE(f.Corner(0).isApprox(Vec3d(1.1, 0, 0.9), 1e-12)) << f.Corner(0).transpose();
}

TEST(CalibrationProblem, NonFiniteAndBadObservationsAreRejectedAndCounted) {
  CalibrationProblem p;
  p.frames.resize(2);
  p.fiducials.resize(1);
  Observation o;
  EXPECT_TRUE(p.AddObservation(o));
  o.pixel = {NAN, 1};
  EXPECT_FALSE(p.AddObservation(o));
  o.pixel = {1, INFINITY};
  EXPECT_FALSE(p.AddObservation(o));
  o.pixel = {1, 1};
  o.sigma_px = 0;
  EXPECT_FALSE(p.AddObservation(o));
  o.sigma_px = 1;
  o.corner = 4;
  EXPECT_FALSE(p.AddObservation(o));
  o.corner = 0;
  o.frame = 2;
  EXPECT_FALSE(p.AddObservation(o));
  EXPECT_EQ(p.observations.size(), 1u);
  EXPECT_EQ(p.rejected.non_finite, 2);
  EXPECT_EQ(p.rejected.bad_sigma, 1);
  EXPECT_EQ(p.rejected.bad_index, 2);
  EXPECT_EQ(p.rejected.total(), 5);
}

class CalibrationDataset : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("soi_calib_ds_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

testing::SyntheticData OfficeRun(int frames) {
  testing::SyntheticOptions o;
  o.scene_file = std::string(SOI_SCENES_DIR) + "/office.yaml";
  o.true_camera = testing::TrueNonTelecentricCamera();
  o.frames = frames;
  o.step_m = 0.3;
  o.line_spacing_m = 0.8;
  o.seed = 11;
  auto d = testing::MakeSynthetic(o);
  EXPECT_TRUE(d.ok()) << d.status().ToString();
  return std::move(d).value();
}

TEST_F(CalibrationDataset, RoundTripsThroughACaptureDataset) {
  const testing::SyntheticData d = OfficeRun(30);
  ASSERT_FALSE(d.problem.observations.empty());
  ASSERT_TRUE(testing::WriteSyntheticDataset(dir_, d.problem).ok());
  auto p = LoadProblem(dir_);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->camera.model, "paraboloid_nontelecentric");
  ASSERT_EQ(p->frames.size(), d.problem.frames.size());
  ASSERT_EQ(p->fiducials.size(), d.problem.fiducials.size());
  ASSERT_EQ(p->observations.size(), d.problem.observations.size());
  EXPECT_EQ(p->rejected.total(), 0);
  for (size_t j = 0; j < p->fiducials.size(); ++j) {
    EXPECT_TRUE(p->fiducials[j].T_world_tag.translation().isApprox(
        d.problem.fiducials[j].T_world_tag.translation(), 1e-12));
    EXPECT_TRUE(p->fiducials[j].orientation_known);
  }
  for (size_t i = 0; i < p->frames.size(); ++i) {
    EXPECT_TRUE(p->frames[i].T_world_camera.translation().isApprox(
        d.problem.frames[i].T_world_camera.translation(), 1e-12));
    EXPECT_NEAR(p->frames[i].odometry.theta, d.problem.frames[i].odometry.theta, 1e-12);
  }
  // Pixels travel as float32.
  double worst = 0;
  for (size_t k = 0; k < p->observations.size(); ++k) {
    worst = std::max(worst, (p->observations[k].pixel - d.problem.observations[k].pixel).norm());
  }
  EXPECT_LT(worst, 1e-3);
}

TEST_F(CalibrationDataset, TagsWithoutOrientationFaceTheirViewers) {
  const testing::SyntheticData d = OfficeRun(30);
  ASSERT_TRUE(testing::WriteSyntheticDataset(dir_, d.problem, /*drop_orientation=*/true).ok());
  auto p = LoadProblem(dir_);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  const std::vector<int> seen = p->ObservationsPerFiducial();
  for (size_t j = 0; j < p->fiducials.size(); ++j) {
    EXPECT_FALSE(p->fiducials[j].orientation_known);
    if (seen[j] == 0) continue;
    const Vec3d n_est = p->fiducials[j].T_world_tag.rotate(Vec3d::UnitZ());
    const Vec3d n_true = d.true_tags[j].rotate(Vec3d::UnitZ());
    // Wall tags: the guess is within the view cone of the truth.
    EXPECT_GT(n_est.dot(n_true), std::cos(80 * M_PI / 180)) << "fiducial " << j;
  }
}

TEST(CalibrationProblemJson, ErrorsNameTheField) {
  using nlohmann::json;
  auto r = FiducialsFromJson(json::parse(R"([{"family": "tag36h11", "id": 3, "size": 0.2}])"),
                             "metadata.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("fiducials[0].position"), std::string::npos)
      << r.status().message();
  r = FiducialsFromJson(
      json::parse(R"([{"family": "tag36h11", "id": 3, "size": -1, "position": [0, 0, 1]}])"),
      "metadata.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("fiducials[0].size"), std::string::npos);
  r = FiducialsFromJson(
      json::parse(R"([{"family": "tag36h11", "id": 1, "size": 0.2, "position": [0, "a", 1]}])"),
      "metadata.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("fiducials[0].position[1]"), std::string::npos);
  r = FiducialsFromJson(json::parse(R"([{"family": "tag36h11", "id": 1, "size": 0.2,
      "position": [0, 0, 1]}, {"family": "tag36h11", "id": 1, "size": 0.2,
      "position": [1, 0, 1]}])"),
                        "metadata.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("duplicate"), std::string::npos);
  auto c = camera::CameraSpecFromJson(json::parse(R"({"model": "paraboloid", "width": 1024,
      "height": 1024, "parameters": {"focal_radius": 500, "cx": 511.5}})"),
                                      "metadata.json: camera_intrinsics");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("camera_intrinsics"), std::string::npos);
  EXPECT_NE(c.status().message().find("cy"), std::string::npos) << c.status().message();
}

}  // namespace
}  // namespace soi::calib
