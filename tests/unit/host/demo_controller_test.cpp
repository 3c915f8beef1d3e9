// The demo controller (`soi demo`'s work): options rejected by name, its programs found or every
// place named, and a stage that fails (a simulator that exits at once) stopping the demo with a
// status that names the stage's log, before any report (after the check of the scene's
// fiducials, which keeps the office's); a dynamic scene filmed and rendered by spacetime
// tetrahedra instead of the cart's stages.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "options_test_util.hpp"
#include "soi/host/demo/controller.hpp"
#include "temp_path.hpp"

namespace soi::demo {
namespace {

namespace fs = std::filesystem;

DemoRunOptions Valid() {
  DemoRunOptions o;
  o.soi_exe = "/usr/bin/soi";
  return o;
}

TEST(DemoRun, OptionsAreValidatedByName) {
  EXPECT_TRUE(Valid().Validate().ok());
  DemoRunOptions o = Valid();
  o.soi_exe.clear();
  soi::testing::ExpectRejected(o, "soi_exe");
  o = Valid();
  o.spacing_m = -0.5;
  soi::testing::ExpectRejected(o, "spacing_m");
  o = Valid();
  o.console_port = 70000;
  soi::testing::ExpectRejected(o, "console_port");
  o = Valid();
  o.camera_size = 32;
  soi::testing::ExpectRejected(o, "camera_size");
  // The run refuses them before it starts anything.
  o = Valid();
  o.camera_size = 4096;
  EXPECT_EQ(RunDemo(o).status().code(), StatusCode::kInvalidArgument);
  // A scene found nowhere is the scene's fault.
  o = Valid();
  o.scene = "no-such-scene-anywhere";
  const Status s = RunDemo(o).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("scene"), std::string::npos) << s.message();
}

TEST(DemoRun, FindsAProgramNextToSoiOrNamesEveryPlace) {
  const fs::path root = sim::hil::TempPath("soi_demo_find");
  fs::create_directories(root / "bin");
  const fs::path sim = root / "bin" / "soi-sim";
  {
    std::ofstream f(sim);
    f << "#!/bin/sh\n";
  }
  fs::permissions(sim, fs::perms::owner_all);
  auto found = FindProgram("soi-sim", (root / "bin" / "soi").string(), "hw_sim/soi-sim");
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  EXPECT_EQ(*found, sim.string());
  auto missing =
      FindProgram("soi-no-such-program", (root / "bin" / "soi").string(), "nowhere/soi-none");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find((root / "bin" / "soi-no-such-program").string()),
            std::string::npos)
      << missing.status().message();
  std::error_code ec;
  fs::remove_all(root, ec);
}

TEST(DemoRun, AFailingSimulatorStopsTheDemoAtItsFirstStage) {
  const fs::path root = sim::hil::TempPath("soi_demo_fail");
  DemoRunOptions o = Valid();
  o.scene = std::string(SOI_SCENES_DIR) + "/office.yaml";
  o.out = (root / "out").string();
  o.soi_exe = SOI_EXE;  // the fiducial check before the simulator runs `soi plan-fiducials`
  o.sim_exe = "/bin/false";
  o.cartd_exe = "/bin/false";
  std::vector<std::string> printed;
  o.print = [&printed](std::string_view line) { printed.emplace_back(line); };
  const Status s = RunDemo(o).status();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("soi-sim survey failed"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("soi-sim-survey.log"), std::string::npos) << s.message();
  ASSERT_GE(printed.size(), 2u);
  EXPECT_EQ(printed[0].rfind("soi demo: scene office", 0), 0u) << printed[0];
  EXPECT_EQ(printed.back().rfind("== 2/14 simulator", 0), 0u) << printed.back();
  // The office's own tags are enough for the demo cart's camera: kept, and the check says so.
  EXPECT_TRUE(fs::exists(root / "out" / "fiducial-check" / "check.json"));
  EXPECT_FALSE(fs::exists(root / "out" / "fiducial-plan"));
  EXPECT_TRUE(fs::exists(root / "out" / "logs"));
  EXPECT_FALSE(fs::exists(root / "out" / "report.html"));
  std::error_code ec;
  fs::remove_all(root, ec);
}

// A dynamic scene: the video rig and spacetime tetrahedra instead of the cart's stages, each
// skipped stage said with its reason, the figures and the report's section written.
TEST(DemoRun, ADynamicSceneIsFilmedAndRenderedBySpacetimeTetrahedra) {
  const fs::path root = sim::hil::TempPath("soi_demo_dynamic");
  DemoRunOptions o = Valid();
  o.scene = std::string(SOI_SCENES_DIR) + "/stage.yaml";
  o.quick = true;
  o.out = (root / "out").string();
  o.soi_exe = SOI_EXE;
  o.sim_exe = SOI_SIM_EXE;
  o.cartd_exe = "/bin/false";  // never started for a dynamic scene
  o.progress.write = [](std::string_view) {};
  std::vector<std::string> printed;
  o.print = [&printed](std::string_view line) { printed.emplace_back(line); };
  const Result<DemoRunSummary> s = RunDemo(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->stages.size(), 2u);
  EXPECT_EQ(s->stages[0].name.rfind("multi-video capture", 0), 0u) << s->stages[0].name;
  EXPECT_EQ(s->stages[1].name.rfind("spacetime tetrahedra", 0), 0u) << s->stages[1].name;
  EXPECT_TRUE(s->sea_path.empty());
  EXPECT_TRUE(fs::exists(s->video_path)) << s->video_path;
  auto said = [&](const std::string& line) {
    for (const std::string& p : printed)
      if (p == line) return true;
    return false;
  };
  EXPECT_TRUE(
      said("soi demo: calibration: skipped, scene is dynamic: spacetime tetrahedra need no "
           "calibration"));
  EXPECT_TRUE(
      said("soi demo: compression: skipped, scene is dynamic: the cameras' own video files "
           "are rendered"));
  std::ifstream in(s->figures_path);
  std::stringstream figures;
  figures << in.rdbuf();
  EXPECT_NE(figures.str().find("\"offset_rms_s\""), std::string::npos);
  std::ifstream rep(s->report_path);
  std::stringstream report;
  report << rep.rdbuf();
  EXPECT_NE(report.str().find("Spacetime tetrahedra (a dynamic scene)"), std::string::npos);
  std::error_code ec;
  fs::remove_all(root, ec);
}

}  // namespace
}  // namespace soi::demo
