// The planning controller (`soi plan-fiducials`' work) on the office scene: options rejected by
// name, the planned scene, figures and report written, and the check it is given run on the
// scene as written.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "options_test_util.hpp"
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

}  // namespace
}  // namespace soi::planning
