// CameraSpec as JSON (common/src/camera/camera_spec_json.cpp): the round trip every
// machine-written file relies on, and errors that name the field.
#include "soi/common/camera/camera_spec_json.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace soi::camera {
namespace {

using json = nlohmann::json;

CameraSpec Paraboloid() {
  CameraSpec s;
  s.model = "paraboloid";
  s.width = 1024;
  s.height = 768;
  s.parameters = {{"focal_radius", 500}, {"cx", 511.5}, {"cy", 383.5}};
  return s;
}

TEST(CameraSpecJson, RoundTripKeepsEveryField) {
  auto back = CameraSpecFromJson(CameraSpecToJson(Paraboloid()), "test");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->model, "paraboloid");
  EXPECT_EQ(back->width, 1024);
  EXPECT_EQ(back->height, 768);
  EXPECT_EQ(back->format_version, CameraSpec::kFormatVersion);
  EXPECT_DOUBLE_EQ(back->parameters.at("focal_radius"), 500);
  EXPECT_DOUBLE_EQ(back->parameters.at("cy"), 383.5);
}

TEST(CameraSpecJson, AbsentVersionIsVersionOneAndOthersAreRefused) {
  json j = CameraSpecToJson(Paraboloid());
  j.erase("format_version");
  EXPECT_TRUE(CameraSpecFromJson(j, "old.json: camera_intrinsics").ok());
  j["format_version"] = 2;
  auto r = CameraSpecFromJson(j, "new.json: camera_intrinsics");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupported);
  EXPECT_NE(r.status().message().find("new.json: camera_intrinsics.format_version"),
            std::string::npos)
      << r.status().message();
}

TEST(CameraSpecJson, ErrorsNameTheField) {
  const std::string where = "RUN/metadata.json: camera_intrinsics";
  struct Case {
    json j;
    std::string field;
  };
  json no_model = CameraSpecToJson(Paraboloid());
  no_model.erase("model");
  json zero_width = CameraSpecToJson(Paraboloid());
  zero_width["width"] = 0;
  json huge_height = CameraSpecToJson(Paraboloid());
  huge_height["height"] = 1LL << 40;
  json text_param = CameraSpecToJson(Paraboloid());
  text_param["parameters"]["cx"] = "511.5";
  json bad_model = CameraSpecToJson(Paraboloid());
  bad_model["model"] = "fisheye_of_dreams";
  for (const Case& c : {Case{json::array(), where}, Case{no_model, where + ".model"},
                        Case{zero_width, where + ".width"}, Case{huge_height, where + ".height"},
                        Case{text_param, where + ".parameters.cx"}, Case{bad_model, where}}) {
    auto r = CameraSpecFromJson(c.j, where);
    ASSERT_FALSE(r.ok()) << c.j.dump();
    EXPECT_NE(r.status().message().find(c.field), std::string::npos) << r.status().message();
  }
}

}  // namespace
}  // namespace soi::camera
