#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "soi/common/config/yaml.hpp"

namespace soi::config {
namespace {

using ::testing::HasSubstr;

Document Load(const std::string& text) {
  auto doc = Document::LoadString(text, "cart.yaml");
  EXPECT_TRUE(doc.ok()) << doc.status().ToString();
  return std::move(doc).value();
}

// A small schema in the style of the cart daemon's config.
struct Wheel {
  double radius = 0;
  std::string side;
};
struct CartConfig {
  double rate_hz = 0;
  int camera_index = 0;
  bool simulate = false;
  std::vector<Wheel> wheels;
  std::vector<double> offset;
};
enum class Side { kLeft, kRight };

CartConfig Read(const Document& doc) {
  CartConfig c;
  const Node root = doc.root();
  root.ExpectMap({"format_version", "rate_hz", "camera_index", "simulate", "wheels", "offset"});
  c.rate_hz = root.Number("rate_hz", NumberSpec::Positive("Hz"));
  c.camera_index = static_cast<int>(root.Integer("camera_index", 0, 7, 0));
  c.simulate = root.Bool("simulate", false);
  c.offset = root.Numbers("offset", NumberSpec::Any("metres"), 3, {0, 0, 0});
  for (const Node& w : root.Required("wheels", "a sequence of wheels").Elements(1, 4)) {
    w.ExpectMap({"radius", "side"});
    Wheel wheel;
    wheel.radius = w.Number("radius", NumberSpec::Range(0.01, 1.0, "metres"));
    wheel.side =
        w.Enum<Side>("side", {{"left", Side::kLeft}, {"right", Side::kRight}}) == Side::kLeft
            ? "left"
            : "right";
    c.wheels.push_back(wheel);
  }
  return c;
}

TEST(ConfigYaml, ReadsValidFileWithDefaults) {
  const Document doc = Load(
      "format_version: 1\n"
      "rate_hz: 30\n"
      "wheels:\n"
      "  - {radius: 0.08, side: left}\n"
      "  - radius: 8.0e-2\n"
      "    side: right\n");
  ASSERT_TRUE(doc.CheckFormatVersion({1, 2}).ok());
  const CartConfig c = Read(doc);
  ASSERT_TRUE(doc.status().ok()) << doc.status().ToString();
  EXPECT_DOUBLE_EQ(c.rate_hz, 30);
  EXPECT_EQ(c.camera_index, 0);
  EXPECT_FALSE(c.simulate);
  EXPECT_EQ(c.offset, (std::vector<double>{0, 0, 0}));
  ASSERT_EQ(c.wheels.size(), 2u);
  EXPECT_DOUBLE_EQ(c.wheels[1].radius, 0.08);
  EXPECT_EQ(c.wheels[1].side, "right");
  EXPECT_EQ(doc.visited().at("wheels[1].side").line, 6);
}

TEST(ConfigYaml, SyntaxErrorNamesFileLineAndColumn) {
  const auto doc =
      Document::LoadString("rate_hz: 30\nwheels: [1, 2\nsimulate: true\n", "cart.yaml");
  ASSERT_FALSE(doc.ok());
  EXPECT_EQ(doc.status().code(), StatusCode::kParseError);
  EXPECT_EQ(doc.status().message(),
            "cart.yaml:3:9: YAML syntax error: end of sequence flow not found");
}

TEST(ConfigYaml, MissingFieldNamesEnclosingMapAndPath) {
  const Document doc = Load("rate_hz: 30\nwheels:\n  - side: left\n");
  Read(doc);
  ASSERT_EQ(doc.errors().size(), 1u) << doc.status().ToString();
  EXPECT_EQ(doc.errors()[0],
            "cart.yaml:3:5: wheels[0].radius: missing required field (expected a number in "
            "metres in [0.01, 1])");
}

TEST(ConfigYaml, WrongTypesAndOutOfRange) {
  const Document doc = Load(
      "rate_hz: abc\n"
      "camera_index: 9\n"
      "simulate: perhaps\n"
      "offset: [1, 2]\n"
      "wheels:\n"
      "  - {radius: 5, side: [left]}\n");
  Read(doc);
  const auto& e = doc.errors();
  ASSERT_EQ(e.size(), 6u) << doc.status().ToString();
  EXPECT_EQ(e[0], "cart.yaml:1:10: rate_hz: expected a number in Hz > 0, got 'abc'");
  EXPECT_EQ(e[1], "cart.yaml:2:15: camera_index: expected an integer in [0, 7], got '9'");
  EXPECT_EQ(e[2], "cart.yaml:3:11: simulate: expected true or false, got 'perhaps'");
  EXPECT_EQ(e[3], "cart.yaml:4:9: offset: expected a sequence of 3 numbers, got a sequence of 2");
  EXPECT_EQ(e[4],
            "cart.yaml:6:14: wheels[0].radius: expected a number in metres in [0.01, 1], got '5'");
  EXPECT_EQ(e[5],
            "cart.yaml:6:23: wheels[0].side: expected one of left or right, got a sequence of 1");
  EXPECT_EQ(doc.status().code(), StatusCode::kParseError);
}

TEST(ConfigYaml, UnknownKeysSuggestNearestValidKey) {
  const Document doc = Load(
      "rate_hz: 30\n"
      "simualte: true\n"
      "wheels:\n"
      "  - {radius: 0.1, side: lfet, colour: red}\n");
  Read(doc);
  const auto& e = doc.errors();
  ASSERT_EQ(e.size(), 3u) << doc.status().ToString();
  EXPECT_EQ(e[0], "cart.yaml:2:1: simualte: unknown key 'simualte' (did you mean 'simulate'?)");
  EXPECT_THAT(e[1], HasSubstr("cart.yaml:4:31: wheels[0].colour: unknown key 'colour'; allowed "
                              "keys: radius, side"));
  EXPECT_EQ(e[2],
            "cart.yaml:4:25: wheels[0].side: expected one of left or right, got 'lfet' (did you "
            "mean 'left'?)");
}

TEST(ConfigYaml, DuplicateKeyAndWrongContainer) {
  const Document doc = Load("rate_hz: 30\nrate_hz: 31\nwheels: {radius: 1}\n");
  Read(doc);
  ASSERT_GE(doc.errors().size(), 2u);
  EXPECT_EQ(doc.errors()[0], "cart.yaml:2:1: rate_hz: duplicate key 'rate_hz'");
  EXPECT_EQ(doc.errors()[1], "cart.yaml:3:9: wheels: expected a sequence, got a map");
}

TEST(ConfigYaml, FormatVersion) {
  EXPECT_EQ(*Load("format_version: 2\n").CheckFormatVersion({1, 2}), 2);
  const auto unknown = Load("rate_hz: 1\nformat_version: 7\n").CheckFormatVersion({1, 2});
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(unknown.status().message(),
            "cart.yaml:2:17: format_version: unsupported version 7 (this build reads version 1, "
            "2)");
  const auto missing = Load("rate_hz: 1\n").CheckFormatVersion({1});
  EXPECT_THAT(missing.status().message(), HasSubstr("format_version: missing"));
  const auto text = Load("format_version: one\n").CheckFormatVersion({1});
  EXPECT_THAT(text.status().message(),
              HasSubstr("cart.yaml:1:17: format_version: expected an integer, got 'one'"));
}

TEST(ConfigYaml, NullValueOfRequiredFieldPointsAtKey) {
  const Document doc = Load("rate_hz:\nwheels: [{radius: 0.1, side: left}]\n");
  Read(doc);
  ASSERT_EQ(doc.errors().size(), 1u) << doc.status().ToString();
  EXPECT_THAT(doc.errors()[0], HasSubstr("cart.yaml:1:1: rate_hz: missing required value"));
}

TEST(ConfigYaml, FilesAndLimits) {
  const auto missing = Document::LoadFile("no-such-dir/none.yaml");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("no-such-dir/none.yaml"));

  const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / "cfg_test.yaml";
  std::ofstream(p) << "rate_hz: 5\nwheels: [{radius: 0.1, side: left}]\n";
  const auto doc = Document::LoadFile(p);
  ASSERT_TRUE(doc.ok());
  Read(*doc);
  EXPECT_TRUE(doc->ok());
  EXPECT_EQ(doc->file(), p.string());

  const auto deep = Document::LoadString(std::string(100, '[') + std::string(100, ']'), "deep");
  EXPECT_THAT(deep.status().message(), HasSubstr("deep:1: brackets nested deeper than 32"));
  // Brackets inside quotes and comments do not count.
  EXPECT_TRUE(Document::LoadString(
                  "a: '" + std::string(100, '[') + "' # " + std::string(100, '{') + "\n", "quoted")
                  .ok());
  std::string block;
  for (int i = 0; i < 100; ++i) block += "- ";
  EXPECT_THAT(Document::LoadString(block + "x\n", "block").status().message(),
              HasSubstr("block:1: nesting deeper than"));
  LoadLimits small;
  small.max_bytes = 4;
  EXPECT_THAT(Document::LoadString("a: 12345", "big", small).status().message(),
              HasSubstr("8 bytes is more than the 4"));
}

TEST(ConfigYaml, EditDistanceAndNearest) {
  EXPECT_EQ(EditDistance("height", "heigth"), 1u);
  EXPECT_EQ(EditDistance("", "abc"), 3u);
  const std::string_view keys[] = {"height", "material", "materials"};
  EXPECT_EQ(NearestWord("hieght", keys), "height");
  EXPECT_EQ(NearestWord("colour", keys), "");
}

TEST(ConfigYaml, LocatedMessageUsesNearestVisitedAncestor) {
  const Document doc = Load("rooms:\n  - name: a\n    walls: {height: 2}\n");
  (void)doc.root()["rooms"].Elements()[0]["walls"];
  EXPECT_EQ(LocatedMessage(doc.file(), doc.visited(), "rooms[0].walls.material", "unknown"),
            "cart.yaml:3:12: rooms[0].walls.material: unknown");
  EXPECT_EQ(LocatedMessage(doc.file(), doc.visited(), "lights", "x"), "cart.yaml: lights: x");
}

}  // namespace
}  // namespace soi::config
