// The planning controller (`soi plan-fiducials`' work) on the office scene: options rejected by
// name, the planned scene, figures and report written, and the check it is given run on the
// scene as written; on every built-in and test scene, a plan for the demo cart's camera that the
// scene validator accepts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "options_test_util.hpp"
#include "soi/common/scene/scene.hpp"
#include "soi/host/planning/controller.hpp"
#include "temp_path.hpp"

namespace soi::planning {
namespace {

namespace fs = std::filesystem;

PlanningRunOptions Valid() {
  PlanningRunOptions o;
  o.scene = std::string(SOI_SCENES_DIR) + "/office.yaml";
  o.out = "out";
  return o;
}

TEST(PlanningRun, OptionsAreValidatedByName) {
  EXPECT_TRUE(Valid().Validate().ok());
  PlanningRunOptions o = Valid();
  o.scene.clear();
  soi::testing::ExpectRejected(o, "scene");
  o = Valid();
  o.out.clear();
  soi::testing::ExpectRejected(o, "out");
  o = Valid();
  o.verify_spacing_m = 0.01;
  soi::testing::ExpectRejected(o, "verify_spacing_m");
  o = Valid();
  o.verify_samples = 0;
  soi::testing::ExpectRejected(o, "verify_samples");
  o = Valid();
  o.verify = true;
  soi::testing::ExpectRejected(o, "verifier");
  o = Valid();
  o.planner.target_bound_m = -1;
  soi::testing::ExpectRejected(o, "target_bound_m");
  EXPECT_EQ(RunPlanning(o).status().code(), StatusCode::kInvalidArgument);
}

TEST(PlanningRun, PlansTheOfficeAndChecksTheSceneAsWritten) {
  const fs::path root = sim::hil::TempPath("soi_planning_run");
  PlanningRunOptions o = Valid();
  o.out = root.string();
  o.planner.target_bound_m = 0.05;
  o.planner.viewpoint_spacing_m = 1.0;
  o.verify = true;
  o.verify_spacing_m = 2.0;
  int checked_fiducials = -1;
  o.verifier = [&](const scene::Scene& planned, const camera::CameraModel&, const VerifyOptions& vo,
                   const VerifyProgressFn& progress) -> Result<VerifyResult> {
    EXPECT_EQ(vo.viewpoint_spacing_m, 2.0);
    checked_fiducials = static_cast<int>(planned.fiducials.size());
    if (progress) progress(1, 1);
    VerifyResult v;
    v.viewpoints.resize(3);
    v.estimated = 3;
    v.bounded = 2;
    v.fraction_meets = 2.0 / 3;
    return v;
  };
  auto s = RunPlanning(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_GT(s->plan.planned.chosen.size(), 0u);
  EXPECT_TRUE(s->plan.planned.meets);
  EXPECT_EQ(checked_fiducials, static_cast<int>(s->plan.planned.chosen.size()));
  ASSERT_TRUE(s->verified.has_value());
  EXPECT_EQ(s->verified->bounded, 2);
  EXPECT_EQ(s->scene_path, (root / "office-planned.yaml").string());
  std::ifstream in(s->json_path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["format"], "soi-fiducial-plan");
  EXPECT_EQ(j["planned"]["fiducials"].get<std::size_t>(), s->plan.planned.chosen.size());
  EXPECT_EQ(j["verify"]["viewpoints"].get<int>(), 3);
  std::ifstream html(s->html_path);
  const std::string page((std::istreambuf_iterator<char>(html)), {});
  EXPECT_NE(page.find("<table>"), std::string::npos);
  EXPECT_NE(page.find("Verified by a rendered capture"), std::string::npos);
  EXPECT_TRUE(fs::exists(s->svg_path));
  fs::remove_all(root);
}

// Scene files of a folder (surveyed maps left out).
std::vector<fs::path> ScenesIn(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() == ".yaml" && name.find("-survey") == std::string::npos)
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(PlanningRun, EverySceneGetsAPlanItsValidatorAccepts) {
  const fs::path root = sim::hil::TempPath("soi_planning_scenes");
  std::vector<fs::path> scenes = ScenesIn(SOI_SCENES_DIR);
  for (const fs::path& p : ScenesIn(SOI_TEST_SCENES_DIR)) scenes.push_back(p);
  ASSERT_GE(scenes.size(), 8u);
  int planned = 0;
  for (const fs::path& scene : scenes) {
    SCOPED_TRACE(scene.string());
    PlanningRunOptions o;
    o.scene = scene.string();
    o.out = (root / scene.stem()).string();
    // The demo cart's camera, its nominal spec at 512 x 512.
    o.camera = SOI_CART_CONFIG_DIR "/camera-paraboloid-nominal-512.yaml";
    o.planner.target_bound_m = 0.05;
    o.planner.viewpoint_spacing_m = 0.8;
    // A mounting plate on every other scene: the validator knows the face stands out.
    o.planner.mount_depth_m = planned % 2 == 0 ? 0.0 : 0.02;
    auto s = RunPlanning(o);
    if (!s.ok()) {
      // A scene without walls to mount on says so; nothing else may fail.
      EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition) << s.status().ToString();
      continue;
    }
    auto loaded = scene::LoadScene(s->scene_path);
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    EXPECT_EQ(loaded->fiducials.size(), s->plan.planned.chosen.size());
    for (const scene::Fiducial& f : loaded->fiducials)
      EXPECT_DOUBLE_EQ(f.mount_depth, o.planner.mount_depth_m);
    std::printf("%-28s %3zu candidates, %2zu fiducials planned, worst bound %.1f mm, %s\n",
                scene.filename().c_str(), s->plan.candidates.size(), s->plan.planned.chosen.size(),
                s->plan.planned.worst_bound_m * 1e3, s->plan.planned.meets ? "meets" : "misses");
    ++planned;
  }
  EXPECT_GE(planned, 8);
  fs::remove_all(root);
}

}  // namespace
}  // namespace soi::planning
