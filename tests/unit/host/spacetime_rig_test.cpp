// rig.json, the crew's account of a multi-video capture: a valid file read field by field (video
// paths resolved against the directory), and every malformed field refused by its name.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "soi/host/spacetime/rig.hpp"

namespace soi::spacetime {
namespace {

nlohmann::json ValidRig() {
  return nlohmann::json::parse(R"({
    "format": "soi-multi-video", "version": 1, "scene": "stage", "layout": "grid",
    "rows": 2, "columns": 2, "target": [0, 0, 1.1], "sound_source": [0, -0.6, 1.4],
    "reference_camera": "cam_00", "positions": "measured with a tape",
    "cameras": [
      {"name": "cam_00", "video": "videos/cam_00.mkv", "row": 0, "column": 0,
       "position": [-0.6, -3.4, 1.7]},
      {"name": "cam_01", "video": "videos/cam_01.mkv", "row": 0, "column": 1,
       "position": [0.6, -3.4, 1.7]},
      {"name": "cam_02", "video": "/elsewhere/cam_02.mkv", "row": 1, "column": 0,
       "position": [-0.6, -3.4, 0.5]},
      {"name": "cam_03", "video": "videos/cam_03.mkv", "row": 1, "column": 1,
       "position": [0.6, -3.4, 0.5]}
    ]})");
}

// Expects `j` refused with an error naming rig.json and `field`.
void ExpectRefused(const nlohmann::json& j, const std::string& field) {
  Result<Rig> r = ParseRig(j.dump(), "/capture");
  ASSERT_FALSE(r.ok()) << "accepted: " << j.dump();
  EXPECT_NE(r.status().message().find("/capture/rig.json"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("'" + field + "'"), std::string::npos)
      << r.status().message() << " (wanted '" << field << "')";
}

TEST(SpacetimeRig, ParsesAValidRig) {
  Result<Rig> r = ParseRig(ValidRig().dump(), "/capture");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->dir, "/capture");
  EXPECT_EQ(r->scene, "stage");
  EXPECT_EQ(r->layout, "grid");
  EXPECT_EQ(r->rows, 2);
  EXPECT_EQ(r->columns, 2);
  EXPECT_EQ(r->target, geom::Vec3d(0, 0, 1.1));
  ASSERT_TRUE(r->sound_source.has_value());
  EXPECT_EQ(*r->sound_source, geom::Vec3d(0, -0.6, 1.4));
  ASSERT_EQ(r->cameras.size(), 4u);
  EXPECT_EQ(r->cameras[1].name, "cam_01");
  EXPECT_EQ(r->cameras[1].video, std::filesystem::path("/capture/videos/cam_01.mkv"));
  EXPECT_EQ(r->cameras[2].video, std::filesystem::path("/elsewhere/cam_02.mkv"));
  EXPECT_EQ(r->cameras[2].row, 1);
  EXPECT_EQ(r->cameras[3].column, 1);
  EXPECT_EQ(r->cameras[3].position, geom::Vec3d(0.6, -3.4, 0.5));
}

TEST(SpacetimeRig, OptionalFieldsHaveDefaults) {
  nlohmann::json j = ValidRig();
  j.erase("scene");
  j.erase("rows");
  j.erase("columns");
  j.erase("sound_source");
  j["layout"] = "arc";
  for (auto& c : j["cameras"]) {
    c.erase("row");
    c.erase("column");
  }
  Result<Rig> r = ParseRig(j.dump(), "/capture");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->scene, "");
  EXPECT_EQ(r->rows, 1);
  EXPECT_EQ(r->columns, 1);
  EXPECT_FALSE(r->sound_source.has_value());
  EXPECT_EQ(r->cameras[3].row, 0);
  EXPECT_EQ(r->cameras[3].column, 0);
}

TEST(SpacetimeRig, EveryMalformedFieldIsNamed) {
  auto with = [](auto&& change) {
    nlohmann::json j = ValidRig();
    change(j);
    return j;
  };
  using J = nlohmann::json;
  ExpectRefused(with([](J& j) { j.erase("format"); }), "format");
  ExpectRefused(with([](J& j) { j["format"] = "soi-object-capture"; }), "format");
  ExpectRefused(with([](J& j) { j.erase("version"); }), "version");
  ExpectRefused(with([](J& j) { j["version"] = 2; }), "version");
  ExpectRefused(with([](J& j) { j["version"] = "1"; }), "version");
  ExpectRefused(with([](J& j) { j["version"] = 1.0; }), "version");
  ExpectRefused(with([](J& j) { j.erase("layout"); }), "layout");
  ExpectRefused(with([](J& j) { j["layout"] = "ring"; }), "layout");
  ExpectRefused(with([](J& j) { j["layout"] = 3; }), "layout");
  ExpectRefused(with([](J& j) { j["rows"] = 0; }), "rows");
  ExpectRefused(with([](J& j) { j["rows"] = 65; }), "rows");
  ExpectRefused(with([](J& j) { j["rows"] = "2"; }), "rows");
  ExpectRefused(with([](J& j) { j["columns"] = 2.5; }), "columns");
  ExpectRefused(with([](J& j) { j.erase("target"); }), "target");
  ExpectRefused(with([](J& j) { j["target"] = {0, 0}; }), "target");
  ExpectRefused(with([](J& j) { j["target"] = {0, "up", 1}; }), "target");
  ExpectRefused(with([](J& j) { j["target"] = "middle"; }), "target");
  ExpectRefused(with([](J& j) { j["sound_source"] = {0, 0, 0, 0}; }), "sound_source");
  ExpectRefused(with([](J& j) { j.erase("cameras"); }), "cameras");
  ExpectRefused(with([](J& j) { j["cameras"] = J::object(); }), "cameras");
  ExpectRefused(with([](J& j) { j["cameras"] = J::array({j["cameras"][0]}); }), "cameras");
  ExpectRefused(with([](J& j) {
                  J many = J::array();
                  for (int k = 0; k < 65; ++k) {
                    J c = j["cameras"][0];
                    c["name"] = "c" + std::to_string(k);
                    many.push_back(c);
                  }
                  j["cameras"] = many;
                }),
                "cameras");
  ExpectRefused(with([](J& j) { j["cameras"][1] = "cam_01"; }), "cameras[1]");
  ExpectRefused(with([](J& j) { j["cameras"][1].erase("name"); }), "cameras[1].name");
  ExpectRefused(with([](J& j) { j["cameras"][1]["name"] = ""; }), "cameras[1].name");
  ExpectRefused(with([](J& j) { j["cameras"][1]["name"] = 1; }), "cameras[1].name");
  ExpectRefused(with([](J& j) { j["cameras"][2]["name"] = "cam_00"; }), "cameras[2].name");
  ExpectRefused(with([](J& j) { j["cameras"][1].erase("video"); }), "cameras[1].video");
  ExpectRefused(with([](J& j) { j["cameras"][1]["video"] = 5; }), "cameras[1].video");
  ExpectRefused(with([](J& j) { j["cameras"][1]["row"] = -1; }), "cameras[1].row");
  ExpectRefused(with([](J& j) { j["cameras"][1]["column"] = 64; }), "cameras[1].column");
  ExpectRefused(with([](J& j) { j["cameras"][1].erase("position"); }), "cameras[1].position");
  ExpectRefused(with([](J& j) { j["cameras"][1]["position"] = {1, 2}; }), "cameras[1].position");
  ExpectRefused(with([](J& j) {
                  j["cameras"][1]["position"] = {1, 2, "3"};
                }),
                "cameras[1].position");
  ExpectRefused(with([](J& j) {
                  j["cameras"][3]["position"] = {1, 2, nullptr};
                }),
                "cameras[3].position");
}

TEST(SpacetimeRig, DuplicateNamesSayWhichName) {
  nlohmann::json j = ValidRig();
  j["cameras"][3]["name"] = "cam_01";
  Result<Rig> r = ParseRig(j.dump(), "/capture");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("'cameras[3].name'"), std::string::npos);
  EXPECT_NE(r.status().message().find("cam_01"), std::string::npos) << r.status().message();
}

TEST(SpacetimeRig, NotJsonOrNotAnObject) {
  for (const char* text : {"", "{", "not json", "[1, 2, 3]", "\"rig\"", "null"}) {
    Result<Rig> r = ParseRig(text, "/capture");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.status().code(), StatusCode::kParseError) << text;
    EXPECT_NE(r.status().message().find("/capture/rig.json"), std::string::npos) << text;
  }
}

// A "format" that is there but no string is an error naming the field, not an exception.
TEST(SpacetimeRig, ANonStringFormatIsAnError) {
  nlohmann::json j = ValidRig();
  j["format"] = 1;
  ExpectRefused(j, "format");
}

// Integers beyond int's range are refused (read at 64 bits, they cannot wrap into the range).
TEST(SpacetimeRig, HugeIntegersAreRefused) {
  nlohmann::json j = ValidRig();
  j["rows"] = 4294967298ull;
  ExpectRefused(j, "rows");
  j = ValidRig();
  j["version"] = 4294967297ull;
  ExpectRefused(j, "version");
  j = ValidRig();
  j["cameras"][1]["row"] = 4294967297ull;
  ExpectRefused(j, "cameras[1].row");
}

TEST(SpacetimeRig, LoadsFromADirectory) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("soi_rig_test_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  Result<Rig> missing = LoadRig(dir);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("rig.json"), std::string::npos);
  std::ofstream(dir / "rig.json") << ValidRig().dump(2);
  Result<Rig> r = LoadRig(dir);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->dir, dir);
  EXPECT_EQ(r->cameras[0].video, dir / "videos" / "cam_00.mkv");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace soi::spacetime
