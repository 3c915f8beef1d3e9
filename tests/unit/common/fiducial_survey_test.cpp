// Surveyed fiducial maps (fiducial/survey.hpp): the file reads back what was written, and every
// malformed field is an error naming its line and what was expected.
#include <gtest/gtest.h>

#include <cmath>

#include "soi/common/fiducial/survey.hpp"

namespace soi::fiducial {
namespace {

constexpr const char* kMap =
    "format_version: 1\n"
    "name: office\n"
    "scene: office\n"
    "sigma_position_m: 0.01\n"
    "sigma_normal_deg: 1.0\n"
    "fiducials:\n"
    "  - {family: tag36h11, id: 0, position: [1.0, 0, 0.9], normal: [0, 1, 0], size: 0.2}\n"
    "  - {family: tag36h11, id: 7, position: [4, 2, 1], normal: [-1, 0, 0], size: 0.2,\n"
    "     sigma_position_m: 0.05, sigma_normal_deg: 3}\n"
    "  - {family: tag36h11, id: 9, position: [2, 3, 1.2], quaternion: [0.9, 0.1, 0.3, 0.2],\n"
    "     size: 0.16, mount: free}\n";

TEST(FiducialSurvey, ParsesSigmasPerTagAndDefaults) {
  auto s = ParseFiducialSurvey(kMap, "map.yaml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->fiducials.size(), 3u);
  EXPECT_EQ(s->scene, "office");
  EXPECT_DOUBLE_EQ(s->fiducials[0].sigma_position_m, 0.01);
  EXPECT_NEAR(s->fiducials[0].sigma_rotation_rad, M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(s->fiducials[1].sigma_position_m, 0.05);
  EXPECT_NEAR(s->fiducials[1].sigma_rotation_rad, 3 * M_PI / 180, 1e-12);
  EXPECT_EQ(s->fiducials[2].tag.mount, scene::Mount::kFree);
  EXPECT_EQ(s->Find(scene::TagFamily::kTag36h11, 7), 1);
  EXPECT_EQ(s->Find(scene::TagFamily::kTag36h11, 8), -1);
  auto map = s->Map();
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_EQ(map->size(), 3u);
}

// What FiducialSurveyYaml writes, LoadFiducialSurvey reads back: positions to 0.1 mm, facings to
// 1e-6, an upright tag by its normal and a turned one by its quaternion (so its corners keep
// their order).
TEST(FiducialSurvey, RoundTripsThroughTheFile) {
  auto s = ParseFiducialSurvey(kMap, "map.yaml");
  ASSERT_TRUE(s.ok());
  const std::string text = FiducialSurveyYaml(*s);
  auto back = ParseFiducialSurvey(text, "written.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString() << "\n" << text;
  ASSERT_EQ(back->fiducials.size(), s->fiducials.size());
  for (std::size_t i = 0; i < s->fiducials.size(); ++i) {
    const SurveyedFiducial& a = s->fiducials[i];
    const SurveyedFiducial& b = back->fiducials[i];
    EXPECT_EQ(a.tag.id, b.tag.id);
    EXPECT_LT((a.tag.pose.translation() - b.tag.pose.translation()).norm(), 1e-4);
    EXPECT_LT(a.tag.pose.rotation().angularDistance(b.tag.pose.rotation()), 1e-5) << i;
    EXPECT_DOUBLE_EQ(a.sigma_position_m, b.sigma_position_m);
    EXPECT_NEAR(a.sigma_rotation_rad, b.sigma_rotation_rad, 1e-12);
    EXPECT_EQ(a.tag.mount, b.tag.mount);
  }
  EXPECT_NE(text.find("quaternion:"), std::string::npos) << "tag 9 is turned in its plane";
}

TEST(FiducialSurvey, ErrorsNameLineFieldAndWhatWasExpected) {
  auto expect_error = [](const std::string& text, const std::string& what) {
    auto s = ParseFiducialSurvey(text, "map.yaml");
    ASSERT_FALSE(s.ok()) << "accepted:\n" << text;
    EXPECT_NE(s.status().message().find(what), std::string::npos)
        << "wanted '" << what << "' in: " << s.status().message();
  };
  const std::string head =
      "format_version: 1\nsigma_position_m: 0.01\nsigma_normal_deg: 1\nfiducials:\n";
  const std::string tag0 =
      "  - {family: tag36h11, id: 0, position: [1, 0, 1], normal: [0, 1, 0], size: 0.2}\n";
  expect_error("format_version: 1\nsigma_normal_deg: 1\nfiducials:\n" + tag0, "sigma_position_m");
  expect_error(head, "fiducials");
  expect_error(head + tag0 + tag0, "listed twice");
  expect_error(head + tag0 + "  - {family: tag36h11, id: 1, position: [1, 0], size: 0.2}\n",
               "map.yaml:6");
  expect_error(head +
                   "  - {family: tag36h11, id: 1, position: [1, 0, 1], normal: [0, 0, 0], "
                   "size: 0.2}\n",
               "normal must not be zero");
  expect_error(head +
                   "  - {family: tag36h11, id: 1, position: [1, 0, 1], normal: [0, 1, 0], "
                   "size: 0.2, sigma_positon_m: 0.1}\n",
               "sigma_position_m");  // the nearest key, suggested
  expect_error(head +
                   "  - {family: tag36h11, id: 1, position: [1, 0, 1], normal: [0, 1, 0], "
                   "size: 0.2, sigma_position_m: -1}\n",
               "> 0");
  expect_error("format_version: 2\n", "format_version");
}

}  // namespace
}  // namespace soi::fiducial
