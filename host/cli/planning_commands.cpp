// `soi plan-fiducials SCENE --out DIR [options]`: where to mount fiducials so every walkable
// viewpoint meets a pose error bound (host/planning/controller.hpp, docs/fiducial-planning.md):
// DIR/<scene>-planned.yaml, DIR/plan.json, DIR/plan.svg and DIR/plan.html. With --verify, the
// plan is checked by a simulated capture of the planned scene (host/eval/plan_verify.hpp).
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "soi/host/eval/plan_verify.hpp"
#include "soi/host/planning/controller.hpp"

namespace soi::cli {
namespace {

constexpr const char* kCommand = "plan-fiducials";  // Fail's prefix: "soi plan-fiducials: ..."

struct Args {
  planning::PlanningRunOptions o;
  std::string heights = "0.9,1.3";
};

void Run(Args& a) {
  a.o.planner.mount_heights_m.clear();
  std::stringstream hs(a.heights);
  for (std::string t; std::getline(hs, t, ',');) {
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str()) Fail(kCommand, kExitUsage, "--heights: '" + t + "' is not a number");
    a.o.planner.mount_heights_m.push_back(v);
  }
  if (Status s = a.o.planner.Validate(); !s.ok()) Fail(kCommand, kExitUsage, s.message());
  a.o.verifier = planning::VerifyPlan;
  auto s = planning::RunPlanning(a.o);
  if (!s.ok()) Fail(kCommand, ExitCodeFor(s.status()), s.status().ToString());
  if (s->check) {
    const planning::FiducialCheck& c = *s->check;
    std::printf(
        "scene's fiducials: of %d viewpoints %d see no tag, %d one, %d two or more (>= %.0f px); "
        "%d within the %.0f mm bound: %s\n",
        c.viewpoints, c.none, c.one, c.two_or_more, a.o.planner.min_footprint_px, c.within_target,
        a.o.planner.target_bound_m * 1e3,
        c.Enough() ? "enough for a capture" : "not enough for a capture (plan fiducials)");
  }
  if (a.o.check_only) {
    std::printf("wrote %s\n", s->json_path.c_str());
    return;
  }
  const planning::PlanResult& r = s->plan;
  const double target_mm = a.o.planner.target_bound_m * 1e3;
  if (s->verified) {
    const planning::VerifyResult& v = *s->verified;
    std::printf(
        "verify: %zu rendered viewpoints (%d posed, %d bounded): bound within the %.0f mm "
        "target at %.1f %%, true error within the bound at %.1f %% of the bounded, median bound "
        "/ true error %.2f; %.1f s\n",
        v.viewpoints.size(), v.estimated, v.bounded, target_mm, 100 * v.fraction_meets,
        100 * v.fraction_within, v.bound_over_true_error_median, v.seconds);
  }
  std::printf(
      "plan: %zu fiducials (of %zu candidates) for %zu viewpoints at %.0f mm "
      "(%d unachievable): worst bound %.1f mm, median %.1f mm; uniform every %d-th "
      "candidate needs %zu (ratio %.2f); %.1f s\n",
      r.planned.chosen.size(), r.candidates.size(), r.planned.viewpoints.size(), target_mm,
      r.planned.unachievable, r.planned.worst_bound_m * 1e3, r.planned.median_bound_m * 1e3,
      r.uniform_step, r.uniform.chosen.size(), s->uniform_over_planned, r.seconds);
  std::printf("wrote %s, %s, %s and %s\n", s->scene_path.c_str(), s->json_path.c_str(),
              s->svg_path.c_str(), s->html_path.c_str());
}

}  // namespace

void RegisterPlanningCommands(CLI::App& app) {
  auto a = std::make_shared<Args>();
  planning::PlannerOptions& o = a->o.planner;
  CLI::App* c = app.add_subcommand(
      "plan-fiducials", "Place fiducials so every walkable viewpoint meets an error bound");
  c->add_option("scene", a->o.scene, "Scene file (walls, obstacles, walkable region)")->required();
  c->add_option("--out", a->o.out, "Output directory")->required();
  c->add_option("--target-bound", o.target_bound_m, "Error bound every viewpoint must meet (m)");
  c->add_option("--min-visible", o.min_visible, "Fiducials every viewpoint must see");
  c->add_option("--pixel-bound", o.pixel_bound_px, "Detection error bound (px)");
  c->add_option("--fiducial-bound", o.fiducial_bound_m, "Mounting error bound (m)");
  c->add_option("--spacing", o.candidate_spacing_m, "Candidate spacing along walls (m)");
  c->add_option("--heights", a->heights, "Mounting heights, comma-separated (m)");
  c->add_option("--tag-size", o.tag_size_m, "Tag edge (m)");
  c->add_option("--mount-depth", o.mount_depth_m,
                "How far a tag's face stands out of its wall (m; the scene's mount_depth)");
  c->add_option("--viewpoint-spacing", o.viewpoint_spacing_m, "Viewpoint grid spacing (m)");
  c->add_option("--camera-height", o.camera_height_m, "Camera height (m)");
  c->add_option("--min-footprint", o.min_footprint_px,
                "Smallest tag the tracker finds, shortest edge in px (detection_limit_bench)");
  c->add_option("--camera", a->o.camera,
                "The cart's camera: a CameraSpec YAML (its calibration's camera.yaml, the "
                "mirror's nominal spec) or a capture run's directory (default: the ideal "
                "paraboloid, 1024 x 1024, focal radius 512)");
  c->add_option("--threads", o.threads, "Worker threads");
  c->add_flag("--check", a->o.check_only,
              "Only check the scene's own fiducials for the camera (DIR/check.json), no plan");
  c->add_flag("--verify", a->o.verify,
              "Check the plan by a rendered capture of the planned scene (detect, pose, bound)");
  c->add_option("--verify-spacing", a->o.verify_spacing_m, "Viewpoint spacing of the check (m)")
      ->check(CLI::Range(0.05, 100.0));
  c->add_option("--verify-samples", a->o.verify_samples, "Rendered samples per pixel of the check")
      ->check(CLI::Range(1, 64));
  c->callback([a] { Run(*a); });
}

}  // namespace soi::cli
