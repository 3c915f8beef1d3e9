// The simulated survey (hw_sim/world/survey.hpp): its errors have the stated statistics, the
// blunders are where and how large they should be, and the file it writes is the survey itself.
#include <gtest/gtest.h>

#include <cmath>

#include "soi/hw_sim/world/survey.hpp"

namespace soi::sim {
namespace {

scene::Scene ManyTags(int n) {
  scene::Scene s;
  s.name = "wall of tags";
  for (int i = 0; i < n; ++i) {
    scene::Fiducial f;
    f.id = i;
    f.pose = scene::TagPoseFromNormal({0.3 * i, 0, 1.0}, {0, 1, 0});
    s.fiducials.push_back(f);
  }
  return s;
}

TEST(SimSurvey, ErrorsHaveTheStatedSigmaAndOneTagInTwentyIsABlunder) {
  const scene::Scene s = ManyTags(400);
  SurveyOptions o;
  o.seed = 7;
  auto r = SurveyScene(s, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->errors.size(), 400u);
  double sum2 = 0, tilt2 = 0;
  int n = 0, blunders = 0;
  for (std::size_t i = 0; i < r->errors.size(); ++i) {
    const SurveyError& e = r->errors[i];
    const scene::Fiducial& truth = s.fiducials[i];
    const scene::Fiducial& got = r->survey.fiducials[i].tag;
    EXPECT_NEAR((got.pose.translation() - truth.pose.translation()).norm(), e.position_error_m,
                1e-12);
    if (e.blunder) {
      ++blunders;
      // Along the wall: the offset has no component across it beyond the tape's sigma.
      const geom::Vec3d d = got.pose.translation() - truth.pose.translation();
      EXPECT_GT(d.norm(), o.blunder_min_m - 5 * o.sigma_position_m);
      EXPECT_LT(d.norm(), o.blunder_max_m + 5 * o.sigma_position_m);
      EXPECT_LT(std::abs(d.dot(truth.normal())), 5 * o.sigma_position_m);
      continue;
    }
    sum2 += e.position_error_m * e.position_error_m;
    tilt2 += e.normal_error_deg * e.normal_error_deg;
    ++n;
  }
  EXPECT_EQ(blunders, 20);
  // 3 axes of sigma each; 2 tilt axes. Within 10 % on 380 samples.
  EXPECT_NEAR(std::sqrt(sum2 / n / 3), o.sigma_position_m, 0.1 * o.sigma_position_m);
  EXPECT_NEAR(std::sqrt(tilt2 / n / 2), o.sigma_normal_deg, 0.1 * o.sigma_normal_deg);
  EXPECT_DOUBLE_EQ(r->survey.sigma_position_m, o.sigma_position_m);
  EXPECT_EQ(r->survey.scene, s.name);
}

TEST(SimSurvey, SeedDecidesAndTheFileReadsBack) {
  const scene::Scene s = ManyTags(6);
  SurveyOptions o;
  auto a = SurveyScene(s, o), b = SurveyScene(s, o);
  o.seed = 2;
  auto c = SurveyScene(s, o);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  const std::string ya = fiducial::FiducialSurveyYaml(a->survey);
  EXPECT_EQ(ya, fiducial::FiducialSurveyYaml(b->survey));
  EXPECT_NE(ya, fiducial::FiducialSurveyYaml(c->survey));
  int blunders = 0;
  for (const SurveyError& e : a->errors) blunders += e.blunder ? 1 : 0;
  EXPECT_EQ(blunders, 1) << "at least one blunder when the fraction is above zero";
  auto back = fiducial::ParseFiducialSurvey(ya, "survey.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  for (std::size_t i = 0; i < s.fiducials.size(); ++i)
    EXPECT_LT(
        (back->fiducials[i].tag.pose.translation() - a->survey.fiducials[i].tag.pose.translation())
            .norm(),
        1e-4);
}

TEST(SimSurvey, RejectsWhatItCannotSurvey) {
  SurveyOptions o;
  EXPECT_FALSE(SurveyScene(scene::Scene{}, o).ok());
  o.blunder_fraction = 1.5;
  EXPECT_NE(SurveyScene(ManyTags(3), o).status().message().find("blunder_fraction"),
            std::string::npos);
  o = {};
  o.sigma_position_m = std::nan("");
  EXPECT_FALSE(SurveyScene(ManyTags(3), o).ok());
  o = {};
  o.blunder_fraction = 0;
  auto r = SurveyScene(ManyTags(3), o);
  ASSERT_TRUE(r.ok());
  for (const SurveyError& e : r->errors) EXPECT_FALSE(e.blunder);
}

}  // namespace
}  // namespace soi::sim
