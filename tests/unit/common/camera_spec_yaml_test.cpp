// CameraSpec YAML files: round trip through CameraSpecToYaml, and located errors for every kind
// of bad field.
#include "soi/common/camera/camera_spec_yaml.hpp"

#include <gtest/gtest.h>

#include "camera_specs.hpp"

namespace soi::camera {
namespace {

TEST(CameraSpecYaml, RoundTripsEveryTestCamera) {
  for (const CameraSpec& spec : {testing::ParaboloidSpec(), testing::NonTelecentricSpec()}) {
    auto back = LoadCameraSpecString(CameraSpecToYaml(spec), "cam.yaml");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(back->model, spec.model);
    EXPECT_EQ(back->width, spec.width);
    EXPECT_EQ(back->height, spec.height);
    EXPECT_EQ(back->parameters, spec.parameters);  // %.17g: exact
    EXPECT_TRUE(CreateCameraModel(*back).ok());
  }
}

TEST(CameraSpecYaml, ReadsTheDocumentedForm) {
  auto spec = LoadCameraSpecString(
      "format_version: 1\nmodel: paraboloid\nwidth: 640\nheight: 480\n"
      "parameters: {focal_radius: 240, cx: 319.5, cy: 239.5}\n",
      "cam.yaml");
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->model, "paraboloid");
  EXPECT_EQ(spec->width, 640);
  EXPECT_DOUBLE_EQ(spec->parameters.at("cx"), 319.5);
}

struct BadCase {
  const char* text;
  const char* expected;  // a piece of the message
};

TEST(CameraSpecYaml, BadFieldsAreLocated) {
  const BadCase cases[] = {
      {"format_version: 1\nmodel: parabolid\nwidth: 64\nheight: 64\n", "cam.yaml:2:8: model"},
      {"format_version: 1\nmodel: paraboloid\nwidth: -4\nheight: 64\n", "cam.yaml:3:8: width"},
      {"format_version: 1\nmodel: paraboloid\nwidth: 64\n", "height: missing"},
      {"format_version: 1\nmodel: paraboloid\nwidth: 64\nheight: 64\nparameters: {cx: abc}\n",
       "cam.yaml:5:18: parameters.cx"},
      {"format_version: 1\nmodel: paraboloid\nwidth: 64\nheight: 64\n"
       "parameters:\n  focal_radius: 32\n  cx: 31.5\n  cy: 31.5\n  skew: 1\n",
       "cam.yaml:9:9: parameters.skew"},
      {"format_version: 1\nmodel: paraboloid\nwidth: 64\nheight: 64\n"
       "parameters:\n  focal_radius: -32\n  cx: 31.5\n  cy: 31.5\n",
       "cam.yaml:6:17: parameters.focal_radius"},
      {"format_version: 1\nmodel: paraboloid\nwidth: 64\nheight: 64\nlens: 3\n", "lens"},
      {"format_version: 7\nmodel: paraboloid\nwidth: 64\nheight: 64\n", "format_version"},
      {"model: [\n", "cam.yaml:"},
  };
  for (const BadCase& c : cases) {
    auto spec = LoadCameraSpecString(c.text, "cam.yaml");
    ASSERT_FALSE(spec.ok()) << c.text;
    EXPECT_NE(spec.status().message().find(c.expected), std::string::npos)
        << "wanted '" << c.expected << "' in: " << spec.status().message();
  }
}

TEST(CameraSpecYaml, AMissingFileNamesThePath) {
  auto spec = LoadCameraSpec("no-such-dir/cam.yaml");
  ASSERT_FALSE(spec.ok());
  EXPECT_NE(spec.status().message().find("no-such-dir/cam.yaml"), std::string::npos);
}

}  // namespace
}  // namespace soi::camera
