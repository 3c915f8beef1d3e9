// The path files shared by `soi render --path` and `soi walk`: each form parses to the same
// points, a recorded walk keeps its views through a write and read, and errors name the file,
// line (or node) and field.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "soi/host/render/path_file.hpp"

namespace soi::render {
namespace {

TEST(PathFile, PlainHeaderedAndRecordedCsvGiveTheSamePoints) {
  for (const char* text : {"0,0\n1,2.5\n", "x,y\n0,0\n1,2.5\n", "# a path\ny , x\n0,0\n2.5,1\n",
                           "t_s,x,y,yaw_deg,pitch_deg,fov_deg\n0,0,0,10,0,60\n1,1,2.5,20,5,70\n",
                           "0,0,0,10,0,60\r\n1,1,2.5,20,5,70\r\n"}) {
    auto f = ParsePathCsv(text, "p.csv");
    ASSERT_TRUE(f.ok()) << text << ": " << f.status().ToString();
    ASSERT_EQ(f->points.size(), 2u) << text;
    EXPECT_DOUBLE_EQ(f->points[1].x, 1.0) << text;
    EXPECT_DOUBLE_EQ(f->points[1].y, 2.5) << text;
  }
  auto plain = ParsePathCsv("0,0\n1,2\n", "p.csv");
  EXPECT_FALSE(plain->timed());
  EXPECT_FALSE(plain->has_views());
  auto rec = ParsePathCsv("t_s,x,y,yaw_deg,pitch_deg,fov_deg\n0,0,0,10,0,60\n1,1,2,20,5,70\n", "r");
  ASSERT_TRUE(rec.ok());
  EXPECT_TRUE(rec->timed());
  EXPECT_TRUE(rec->has_views());
  EXPECT_DOUBLE_EQ(*rec->points[1].yaw_deg, 20);
  EXPECT_DOUBLE_EQ(*rec->points[1].pitch_deg, 5);
  EXPECT_DOUBLE_EQ(*rec->points[1].fov_deg, 70);
  // Optional columns: only those named.
  auto some = ParsePathCsv("x,y,fov_deg\n0,0,80\n", "s");
  ASSERT_TRUE(some.ok());
  EXPECT_FALSE(some->points[0].t_s.has_value());
  EXPECT_DOUBLE_EQ(*some->points[0].fov_deg, 80);
}

TEST(PathFile, YamlPointsAndWalkPath) {
  auto a = ParsePathYaml("format_version: 1\npoints: [[0, 0], [1, 2.5]]\n", "a.yaml");
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_EQ(a->points.size(), 2u);
  EXPECT_DOUBLE_EQ(a->points[1].y, 2.5);
  EXPECT_FALSE(a->speed_m_s.has_value());
  auto b = ParsePathYaml("name: x\nwalk_path:\n  speed: 0.5\n  points: [[0, 0], [1, 2.5]]\n", "b");
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_DOUBLE_EQ(*b->speed_m_s, 0.5);
  EXPECT_DOUBLE_EQ(b->points[1].x, 1.0);
}

TEST(PathFile, RecordedWalkRoundTrips) {
  const auto file = std::filesystem::path(testing::TempDir()) / "render_path_rt.csv";
  std::vector<PathPoint> pts = {{1.25, -2, 0.0, 30.0, -5.0, 75.0}, {1.5, -2, 0.5, 35.0, 0.0, 60.0}};
  ASSERT_TRUE(WritePathCsv(file, pts).ok());
  auto back = ReadPathFile(file);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->points.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_DOUBLE_EQ(back->points[i].x, pts[i].x);
    EXPECT_DOUBLE_EQ(*back->points[i].t_s, *pts[i].t_s);
    EXPECT_DOUBLE_EQ(*back->points[i].yaw_deg, *pts[i].yaw_deg);
    EXPECT_DOUBLE_EQ(*back->points[i].pitch_deg, *pts[i].pitch_deg);
    EXPECT_DOUBLE_EQ(*back->points[i].fov_deg, *pts[i].fov_deg);
  }
  std::filesystem::remove(file);
}

TEST(PathFile, ErrorsNameFileLineAndField) {
  const auto msg = [](const Result<PathFile>& r) {
    return r.ok() ? std::string() : r.status().message();
  };
  auto r = ParsePathCsv("x,y\n0,0\n1,zz\n", "p.csv");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(msg(r).find("p.csv:3: field y"), std::string::npos) << msg(r);
  r = ParsePathCsv("x,q\n", "p.csv");
  EXPECT_NE(msg(r).find("p.csv:1: header field 2 'q'"), std::string::npos) << msg(r);
  r = ParsePathCsv("t_s,y\n", "p.csv");
  EXPECT_NE(msg(r).find("expected columns x and y"), std::string::npos) << msg(r);
  r = ParsePathCsv("1,2,3\n", "p.csv");
  EXPECT_NE(msg(r).find("p.csv:1"), std::string::npos) << msg(r);
  r = ParsePathCsv("0,0\n1,2,3\n", "p.csv");
  EXPECT_NE(msg(r).find("p.csv:2: expected 2 fields, found 3"), std::string::npos) << msg(r);
  r = ParsePathCsv("t_s,x,y\n1,0,0\n0.5,1,1\n", "p.csv");
  EXPECT_NE(msg(r).find("p.csv:3: field t_s"), std::string::npos) << msg(r);
  r = ParsePathCsv("x,y,fov_deg\n0,0,180\n", "p.csv");
  EXPECT_NE(msg(r).find("p.csv:2: field fov_deg"), std::string::npos) << msg(r);
  r = ParsePathCsv("x,y,pitch_deg\n0,0,-90\n", "p.csv");
  EXPECT_NE(msg(r).find("field pitch_deg"), std::string::npos) << msg(r);
  r = ParsePathCsv("x,y\n0,nan\n", "p.csv");
  EXPECT_NE(msg(r).find("field y: expected a finite number"), std::string::npos) << msg(r);
  r = ParsePathCsv("x,y\n", "p.csv");
  EXPECT_NE(msg(r).find("no points"), std::string::npos) << msg(r);
  r = ParsePathYaml("format_version: 2\npoints: [[0, 0]]\n", "a.yaml");
  EXPECT_NE(msg(r).find("a.yaml: format_version: expected 1"), std::string::npos) << msg(r);
  r = ParsePathYaml("format_version: 1\npoints: [[0, 0], [1, x]]\n", "a.yaml");
  EXPECT_NE(msg(r).find("a.yaml: points[1]"), std::string::npos) << msg(r);
  r = ParsePathYaml("walk_path:\n  speed: -1\n  points: [[0, 0]]\n", "w.yaml");
  EXPECT_NE(msg(r).find("walk_path.speed"), std::string::npos) << msg(r);
  r = ParsePathYaml("points: [[0, 0]\n", "b.yaml");
  EXPECT_NE(msg(r).find("b.yaml:"), std::string::npos) << msg(r);
  auto none = ReadPathFile(std::filesystem::path(testing::TempDir()) / "no_such_path.csv");
  EXPECT_EQ(none.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(ReadPathFile("path.txt").status().code(), StatusCode::kUnsupported);
}

}  // namespace
}  // namespace soi::render
