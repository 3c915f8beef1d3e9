// Spacetime trajectories (Section 5.2): the file format and its errors (each naming the field),
// sampling (through every key exactly, linear segments linear, splines smooth at their keys)
// and the default tour, which must stay inside the time every camera filmed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "soi/host/spacetime/trajectory.hpp"
#include "spacetime_synthetic.hpp"

namespace soi::spacetime {
namespace {

const char* kValid = R"({
  "format": "soi-spacetime-trajectory", "version": 1, "fps": 30,
  "keys": [
    {"frame": 5, "u": -1.5, "v": 0.25, "time_s": 0.1, "interpolation": "linear"},
    {"frame": 15, "u": 0.5, "time_s": 0.2},
    {"frame": 40, "u": 1.0, "v": -0.5, "time_s": 0.2, "interpolation": "spline"}
  ]
})";

// Expects `text` to be refused with a message naming `field` (and the file).
void ExpectRefused(const std::string& text, const std::string& field) {
  Result<Trajectory> t = ParseTrajectory(text, "tour.json");
  ASSERT_FALSE(t.ok()) << "accepted: " << text;
  EXPECT_NE(t.status().message().find(field), std::string::npos)
      << t.status().message() << " (wanted " << field << ")";
  EXPECT_NE(t.status().message().find("tour.json"), std::string::npos) << t.status().message();
}

std::string WithKeys(const std::string& keys, const std::string& extra = "") {
  return R"({"format": "soi-spacetime-trajectory", "version": 1)" + extra + R"(, "keys": [)" +
         keys + "]}";
}

TEST(SpacetimeTrajectory, ParsesAValidFile) {
  Result<Trajectory> t = ParseTrajectory(kValid, "tour.json");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->fps, 30);
  ASSERT_EQ(t->keys.size(), 3u);
  EXPECT_EQ(t->keys[0].frame, 5);
  EXPECT_EQ(t->keys[0].point.u, -1.5);
  EXPECT_EQ(t->keys[0].point.v, 0.25);
  EXPECT_EQ(t->keys[0].point.time_s, 0.1);
  EXPECT_EQ(t->keys[0].interpolation, KeyInterpolation::kLinear);
  EXPECT_EQ(t->keys[1].point.v, 0.0);                              // v may be left out (a 1-D rig)
  EXPECT_EQ(t->keys[1].interpolation, KeyInterpolation::kSpline);  // the default
  EXPECT_EQ(t->keys[2].interpolation, KeyInterpolation::kSpline);
  EXPECT_TRUE(t->Validate().ok());
  // fps may be left out.
  Result<Trajectory> d = ParseTrajectory(WithKeys(R"({"frame": 0, "u": 0, "time_s": 0},
                                                      {"frame": 1, "u": 0, "time_s": 0})"),
                                         "tour.json");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->fps, 25);
}

TEST(SpacetimeTrajectory, EveryErrorNamesTheField) {
  const std::string k0 = R"({"frame": 0, "u": 0, "time_s": 0})";
  ExpectRefused("not json", "not a JSON object");
  ExpectRefused("[1, 2]", "not a JSON object");
  ExpectRefused(R"({"keys": []})", "'format'");
  ExpectRefused(R"({"format": "soi-multi-video", "keys": []})", "'format'");
  ExpectRefused(WithKeys(k0 + ", " + k0, R"(, "fps": "fast")"), "'fps'");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "u": 0, "time_s": 0})", R"(, "fps": 0)"), "fps");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "u": 0, "time_s": 0})", R"(, "fps": 500)"), "fps");
  ExpectRefused(R"({"format": "soi-spacetime-trajectory"})", "'keys'");
  ExpectRefused(R"({"format": "soi-spacetime-trajectory", "keys": {}})", "'keys'");
  ExpectRefused(WithKeys(k0), "two keys");
  ExpectRefused(WithKeys(k0 + ", 7"), "keys[1]");
  ExpectRefused(WithKeys(k0 + R"(, {"u": 0, "time_s": 0})"), "keys[1].frame");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1.5, "u": 0, "time_s": 0})"), "keys[1].frame");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": -1, "u": 0, "time_s": 0})"), "keys[1].frame");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1e12, "u": 0, "time_s": 0})"), "keys[1].frame");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 5000000000, "u": 0, "time_s": 0})"), "keys[1].frame");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "time_s": 0})"), "keys[1].u");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "u": 0})"), "keys[1].time_s");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "u": "left", "time_s": 0})"), "keys[1].u");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "u": 0, "v": null, "time_s": 0})"), "keys[1].v");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "u": 0, "time_s": 0, "interpolation": "cubic"})"),
                "keys[1].interpolation");
  // Keys whose frames do not increase.
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 4, "u": 0, "time_s": 0},
                              {"frame": 4, "u": 1, "time_s": 0})"),
                "keys[2].frame");
  ExpectRefused(WithKeys(R"({"frame": 9, "u": 0, "time_s": 0}, )" + k0), "keys[1].frame");
  // More than a million output frames.
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 2000000, "u": 0, "time_s": 0})"), "million");
}

// "format" or "interpolation" present but no string: an error naming the field, no exception.
TEST(SpacetimeTrajectory, NonStringFieldsAreErrorsNotExceptions) {
  const std::string k0 = R"({"frame": 0, "u": 0, "time_s": 0})";
  ExpectRefused(R"({"format": 1, "keys": []})", "'format'");
  ExpectRefused(WithKeys(k0 + R"(, {"frame": 1, "u": 0, "time_s": 0, "interpolation": 2})"),
                "keys[1].interpolation");
}

TEST(SpacetimeTrajectory, JsonRoundTripAndFiles) {
  Result<Trajectory> t = ParseTrajectory(kValid, "tour.json");
  ASSERT_TRUE(t.ok());
  Result<Trajectory> back = ParseTrajectory(TrajectoryToJson(*t), "again.json");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->fps, t->fps);
  ASSERT_EQ(back->keys.size(), t->keys.size());
  for (std::size_t k = 0; k < t->keys.size(); ++k) {
    EXPECT_EQ(back->keys[k].frame, t->keys[k].frame);
    EXPECT_EQ(back->keys[k].point.u, t->keys[k].point.u);
    EXPECT_EQ(back->keys[k].point.v, t->keys[k].point.v);
    EXPECT_EQ(back->keys[k].point.time_s, t->keys[k].point.time_s);
    EXPECT_EQ(back->keys[k].interpolation, t->keys[k].interpolation);
  }
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("soi_trajectory_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "t.json") << kValid;
  Result<Trajectory> loaded = LoadTrajectory(dir / "t.json");
  EXPECT_TRUE(loaded.ok()) << loaded.status().ToString();
  Result<Trajectory> missing = LoadTrajectory(dir / "none.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("none.json"), std::string::npos);
  std::ofstream(dir / "bad.json") << "{";
  Result<Trajectory> bad = LoadTrajectory(dir / "bad.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("bad.json"), std::string::npos);
  std::filesystem::remove_all(dir);
}

Trajectory Keys(std::vector<TrajectoryKey> keys) {
  Trajectory t;
  t.fps = 25;
  t.keys = std::move(keys);
  EXPECT_TRUE(t.Validate().ok());
  return t;
}

TEST(SpacetimeTrajectory, SamplesPassThroughTheKeysExactly) {
  for (const KeyInterpolation in : {KeyInterpolation::kLinear, KeyInterpolation::kSpline}) {
    const Trajectory t = Keys({{3, {0.1, 0.2, 0.3}, in},
                               {13, {1.7, -0.4, 0.45}, in},
                               {20, {-0.9, 0.3, 0.5}, in},
                               {41, {2.2, 1.1, 0.9}, in}});
    const std::vector<NavPoint> s = t.Sample();
    ASSERT_EQ(s.size(), 39u);  // frames 3 .. 41
    for (const TrajectoryKey& k : t.keys) {
      const NavPoint& p = s[static_cast<std::size_t>(k.frame - 3)];
      EXPECT_EQ(p.u, k.point.u) << k.frame;
      EXPECT_EQ(p.v, k.point.v) << k.frame;
      EXPECT_EQ(p.time_s, k.point.time_s) << k.frame;
    }
  }
}

TEST(SpacetimeTrajectory, LinearSegmentsAreLinear) {
  const Trajectory t = Keys({{0, {0, 0, 0.1}, KeyInterpolation::kLinear},
                             {10, {2, -1, 0.3}, KeyInterpolation::kLinear},
                             {14, {2, 1, 0.3}, KeyInterpolation::kLinear}});
  const std::vector<NavPoint> s = t.Sample();
  ASSERT_EQ(s.size(), 15u);
  for (int f = 0; f <= 10; ++f) {
    EXPECT_NEAR(s[static_cast<std::size_t>(f)].u, 0.2 * f, 1e-12);
    EXPECT_NEAR(s[static_cast<std::size_t>(f)].v, -0.1 * f, 1e-12);
    EXPECT_NEAR(s[static_cast<std::size_t>(f)].time_s, 0.1 + 0.02 * f, 1e-12);
  }
  for (int f = 10; f <= 14; ++f) {
    EXPECT_NEAR(s[static_cast<std::size_t>(f)].v, -1 + 0.5 * (f - 10), 1e-12);
    EXPECT_NEAR(s[static_cast<std::size_t>(f)].time_s, 0.3, 1e-12);  // a time freeze
  }
}

// One-sided second-order derivative estimates (per frame) at sample f.
double LeftSlope(const std::vector<double>& x, std::size_t f) {
  return (3 * x[f] - 4 * x[f - 1] + x[f - 2]) / 2;
}
double RightSlope(const std::vector<double>& x, std::size_t f) {
  return (-3 * x[f] + 4 * x[f + 1] - x[f + 2]) / 2;
}

// The slopes on both sides of every interior key, of each coordinate.
void ExpectC1(const Trajectory& t, double tolerance) {
  const std::vector<NavPoint> s = t.Sample();
  const int first = t.keys.front().frame;
  for (const auto& get :
       {+[](const NavPoint& p) { return p.u; }, +[](const NavPoint& p) { return p.v; },
        +[](const NavPoint& p) { return p.time_s; }}) {
    std::vector<double> x;
    for (const NavPoint& p : s) x.push_back(get(p));
    for (std::size_t k = 1; k + 1 < t.keys.size(); ++k) {
      const auto f = static_cast<std::size_t>(t.keys[k].frame - first);
      EXPECT_NEAR(LeftSlope(x, f), RightSlope(x, f), tolerance) << "key " << k;
    }
  }
}

TEST(SpacetimeTrajectory, SplinesAreSmoothAtTheirKeys) {
  const Trajectory t = Keys({{0, {0, 0, 0.1}, KeyInterpolation::kSpline},
                             {12, {1.5, 0.5, 0.2}, KeyInterpolation::kSpline},
                             {24, {0.5, -1, 0.5}, KeyInterpolation::kSpline},
                             {36, {2, 0, 0.55}, KeyInterpolation::kSpline},
                             {48, {3, 1, 0.8}, KeyInterpolation::kSpline}});
  // The slopes are about 0.1 a frame; a corner would differ by as much.
  ExpectC1(t, 0.01);
  // The check does catch a corner: the same keys, linear.
  Trajectory lin = t;
  for (TrajectoryKey& k : lin.keys) k.interpolation = KeyInterpolation::kLinear;
  const std::vector<NavPoint> s = lin.Sample();
  std::vector<double> u;
  for (const NavPoint& p : s) u.push_back(p.u);
  EXPECT_GT(std::abs(LeftSlope(u, 12) - RightSlope(u, 12)), 0.1);
}

// Keys unevenly spaced in frames: the spline's velocity per output frame stays continuous at
// the keys (tangents measured per frame).
TEST(SpacetimeTrajectory, SplinesAreSmoothWithUnevenKeySpacing) {
  // Segments of 20, 60 and 20 frames: a spline uniform in the key index would jump in velocity
  // at keys 1 and 2 by (p2 - p0) / 2 * (1/20 - 1/60), 0.017 a frame in u and 0.033 in v, while
  // the one-sided estimates err by under 0.001 on segments this long.
  const Trajectory t = Keys({{0, {0, 0, 0.1}, KeyInterpolation::kSpline},
                             {20, {3, 1, 0.2}, KeyInterpolation::kSpline},
                             {80, {1, -2, 0.5}, KeyInterpolation::kSpline},
                             {100, {4, 0, 0.55}, KeyInterpolation::kSpline}});
  ExpectC1(t, 0.005);
}

TEST(SpacetimeTrajectory, ValidateRefusesBadTrajectories) {
  Trajectory t;
  t.keys = {{0, {}, KeyInterpolation::kLinear}};
  EXPECT_EQ(t.Validate().code(), StatusCode::kInvalidArgument);
  t.keys.push_back({0, {}, KeyInterpolation::kLinear});
  EXPECT_NE(t.Validate().message().find("keys[1].frame"), std::string::npos);
  t.keys[1].frame = 1;
  EXPECT_TRUE(t.Validate().ok());
  t.fps = 0;
  EXPECT_FALSE(t.Validate().ok());
  t.fps = std::nan("");
  EXPECT_FALSE(t.Validate().ok());
}

// Inside the space: between the outer cameras, inside the time every camera filmed.
void ExpectTourInside(const NavigationSpace& s, int cameras, double fps) {
  const Trajectory t = DefaultTrajectory(s, fps);
  ASSERT_TRUE(t.Validate().ok()) << t.Validate().ToString();
  EXPECT_EQ(t.fps, fps);
  double umin = 1e9, umax = -1e9;
  for (int c = 0; c < cameras; ++c) {
    umin = std::min(umin, s.camera_coords(c).x());
    umax = std::max(umax, s.camera_coords(c).x());
  }
  const std::vector<NavPoint> path = t.Sample();
  ASSERT_GT(path.size(), 1u);
  for (std::size_t k = 0; k < path.size(); ++k) {
    const NavPoint& p = path[k];
    ASSERT_GE(p.time_s, s.common_begin_s() - 1e-12) << "frame " << k;
    ASSERT_LE(p.time_s, s.common_end_s() + 1e-12) << "frame " << k;
    ASSERT_GE(p.u, umin - 1e-12) << "frame " << k;
    ASSERT_LE(p.u, umax + 1e-12) << "frame " << k;
    ASSERT_FALSE(s.Locate(p).clamped) << "frame " << k;
  }
}

TEST(SpacetimeTrajectory, DefaultTourStaysInTheCommonSpan) {
  const Rig rig = testing::ArcRig(5);
  for (const int frames : {40, 12, 3}) {
    Result<NavigationSpace> s =
        NavigationSpace::Build(rig, std::vector<int>(5, frames), std::vector<double>(5, 25),
                               testing::Offsets(rig, {0, 0.013, -0.021, 0.007, 0.033}));
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    SCOPED_TRACE(frames);
    ExpectTourInside(*s, 5, 25);
    ExpectTourInside(*s, 5, 30);
  }
}

}  // namespace
}  // namespace soi::spacetime
