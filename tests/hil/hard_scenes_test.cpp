// The whole pipeline on floor plans nobody tuned for: `soi demo --quick` (soi-sim, soi-cartd
// over Modbus RTU, the calibration run, the capture, every host stage) on each hard built-in
// scene at the demo's camera size, the scene's fiducials checked for the cart's camera first
// (kept or planned, as the scene's case asks). Scored against the simulator's truth: the capture
// completes, the live and bundle poses meet the cart's goals, novel views are rendered.
//
// SOI_HARD_SCENES lists the scenes this program runs (the CI sample runs one; `scripts/
// hard-scenes` runs them all). Each case prints its figures, one line a scene.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "soi/host/demo/controller.hpp"
#include "temp_path.hpp"

namespace soi::demo {
namespace {

namespace fs = std::filesystem;

struct HardScene {
  const char* label;  // the test's name
  const char* name;   // the scene's
  DemoRunOptions::Fiducials fiducials;
  const char* why;  // what the scene is hard for
  // The cart cannot get a first fix with these fiducials: the demo must stop at once with the
  // daemon's diagnosis, not retry.
  bool stops = false;
};

// kScene: the hard geometry is the point, so the scene's own tags stay even where the check
// would plan more; kAuto: the check decides (and the report says what it did).
const HardScene kScenes[] = {
    {"l_room", "l-room", DemoRunOptions::Fiducials::kAuto,
     "concave room, inner-corner walls, start 0.45 m from a wall: the check plans more"},
    // With its own eight tags (one a survey blunder of 9.6 cm in the west leg): the capture
    // completes, the live pose is reported against the goal it misses.
    {"l_room_own_tags", "l-room", DemoRunOptions::Fiducials::kScene,
     "concave room with its own eight tags"},
    {"corridor", "corridor", DemoRunOptions::Fiducials::kScene,
     "long corridor, tags near one line ahead"},
    // From its start 1 m off the wall two tags are in view, but through the mirror's nominal
    // spec their fit is 6.2 cm at 1.09 m, just over the 5 % a first fix may have: it stops and
    // says so.
    {"collinear_own_tags", "collinear", DemoRunOptions::Fiducials::kScene,
     "every tag along one wall", true},
    {"collinear", "collinear", DemoRunOptions::Fiducials::kAuto,
     "every tag along one wall: the check plans more"},
    // Its two tags are 12-14 px from midway at 512 px and one tag's corners through the mirror's
    // nominal spec are too vague for a first fix: with its own tags the demo stops and says so;
    // with the check's plan it runs.
    {"facing_own_tags", "facing", DemoRunOptions::Fiducials::kScene,
     "two tags facing each other, too small from midway", true},
    {"facing", "facing", DemoRunOptions::Fiducials::kAuto,
     "two tags facing each other: the check plans more"},
    {"alcove", "alcove", DemoRunOptions::Fiducials::kAuto,
     "one tag in view from the alcove's back; the check plans more"},
};

// gtest names the case by its label (not its bytes).
void PrintTo(const HardScene& s, std::ostream* os) {
  *os << s.label;
}

std::vector<HardScene> Selected() {
  std::vector<HardScene> out;
  std::stringstream names(SOI_HARD_SCENES);
  for (std::string n; std::getline(names, n, ',');)
    for (const HardScene& s : kScenes)
      if (n == s.label) out.push_back(s);
  return out;
}

class HardScenes : public ::testing::TestWithParam<HardScene> {};

TEST_P(HardScenes, DemoCapturesCalibratesCompressesAndWalks) {
  const HardScene& hs = GetParam();
  const fs::path root = sim::hil::TempPath(std::string("soi_hard_") + hs.label);
  DemoRunOptions o;
  o.scene = hs.name;
  o.quick = true;
  o.out = (root / "demo").string();
  o.soi_exe = SOI_EXE;
  o.sim_exe = SOI_SIM_EXE;
  o.cartd_exe = SOI_CARTD_EXE;
  o.fiducials = hs.fiducials;
  std::vector<std::string> printed;
  o.print = [&](std::string_view line) {
    printed.emplace_back(line);
    std::printf("%.*s\n", static_cast<int>(line.size()), line.data());
  };
  const auto t0 = std::chrono::steady_clock::now();
  const Result<DemoRunSummary> s = RunDemo(o);
  if (hs.stops) {
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_FALSE(s.ok()) << hs.label << ": the demo ran without a first fix?";
    const std::string& m = s.status().message();
    std::printf("%s (%s): stopped after %.0f s: %s\n", hs.label, hs.why, seconds, m.c_str());
    EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(m.find("no first fix"), std::string::npos);
    EXPECT_NE(m.find("tag(s) found"), std::string::npos);
    EXPECT_NE(m.find("the floor plan predicts"), std::string::npos);
    EXPECT_NE(m.find("a fix needs"), std::string::npos);
    if (!HasFailure()) fs::remove_all(root);
    return;
  }
  ASSERT_TRUE(s.ok()) << hs.name << ": " << s.status().ToString();
  std::ifstream in(s->figures_path);
  const nlohmann::json f = nlohmann::json::parse(in, nullptr, false);
  ASSERT_TRUE(f.is_object()) << s->figures_path;
  const nlohmann::json& live = f["live_pose"];
  const nlohmann::json& bundle = f["bundle_pose"];
  const nlohmann::json& fid = f["fiducials"];
  std::printf(
      "%s (%s): fiducials %s (%s); %d frames; live pose RMS %.1f mm, %.3f deg; bundle %.1f mm, "
      "%.3f deg; novel views: %zu\n",
      hs.label, hs.why, fid.value("planned", false) ? "planned" : "the scene's",
      fid.value("why", std::string()).c_str(), f["capture"].value("frames", 0),
      live.value("position_rms_m", 0.0) * 1e3, live.value("heading_rms_deg", 0.0),
      bundle.value("position_rms_m", 0.0) * 1e3, bundle.value("heading_rms_deg", 0.0),
      f["novel_views"]["frames"].size());
  EXPECT_GT(f["capture"].value("frames", 0), 100);
  // The cart's goals (docs/cartd.md): live <= 2 cm and 0.5 degree, after the bundle <= 1 cm and
  // 0.2 degree. The live goal holds where the check found the fiducials enough (or planned
  // them); a scene kept against its verdict reports its live pose (the capture must complete
  // and the bundle must still meet its goal).
  const bool enough = fid.value("planned", false) || fid["check"].value("enough", false);
  if (enough) {
    EXPECT_LE(live.value("position_rms_m", 1.0), 0.02) << hs.name;
    EXPECT_LE(live.value("heading_rms_deg", 90.0), 0.5) << hs.name;
  }
  EXPECT_LE(bundle.value("position_rms_m", 1.0), 0.01) << hs.name;
  EXPECT_LE(bundle.value("heading_rms_deg", 90.0), 0.2) << hs.name;
  EXPECT_GT(f["novel_views"]["frames"].size(), 0u) << hs.name;
  EXPECT_TRUE(fs::exists(fs::path(o.out) / "report.html"));
  if (!HasFailure()) fs::remove_all(root);
}

INSTANTIATE_TEST_SUITE_P(Scenes, HardScenes, ::testing::ValuesIn(Selected()),
                         [](const ::testing::TestParamInfo<HardScene>& i) {
                           return std::string(i.param.label);
                         });

}  // namespace
}  // namespace soi::demo
