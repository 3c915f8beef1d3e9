// The fiducial plan of a scene (`soi plan-fiducials`, docs/fiducial-planning.md): where to mount
// fiducials so every walkable viewpoint meets a pose error bound (planner.hpp), written as
// DIR/<scene>-planned.yaml (the scene with its fiducials replaced by the plan: what soi-sim and
// soi-cartd read), DIR/plan.json (the figures, the planned and the uniform placement),
// DIR/plan.svg (the bound over the floor, walls and fiducials) and DIR/plan.html. With `verify`,
// the written scene is checked by a rendered capture (verify.hpp; the caller supplies the
// check) and its figures go into plan.json and plan.html. The scene's own fiducials are checked
// for the camera too (FiducialCheck, in plan.json), or only they with `check_only`
// (DIR/check.json).
//
// The command line parses into PlanningRunOptions and prints the summary; the work, its progress
// and its files are here. Not thread-safe; one run uses planner.threads workers.
#pragma once

#include <optional>
#include <string>

#include "soi/common/core/status.hpp"
#include "soi/host/planning/planner.hpp"
#include "soi/host/planning/verify.hpp"

namespace soi::planning {

struct PlanningRunOptions {
  std::string scene;  // scene file (walls, obstacles, walkable region)
  std::string out;    // output directory (created)
  // The cart's camera: a CameraSpec YAML (its calibration's camera.yaml or the mirror's nominal
  // spec) or a capture run's directory (the camera in its metadata.json); empty: the ideal
  // paraboloid, 1024 x 1024, radius 512.
  std::string camera;
  PlannerOptions planner;
  // Only check the scene's own fiducials for this camera (FiducialCheck): DIR/check.json, no
  // plan.
  bool check_only = false;
  bool verify = false;
  double verify_spacing_m = 1.0;  // viewpoint spacing of the check
  int verify_samples = 4;         // rendered samples per pixel of the check
  PlanVerifier verifier;          // needed with verify

  Status Validate() const;  // Ok, or InvalidArgument naming the field
};

struct PlanningRunSummary {
  std::string scene_name;
  PlanResult plan;
  double uniform_over_planned = 0;       // fiducials of the uniform placement per planned one
  std::optional<VerifyResult> verified;  // with verify
  std::optional<FiducialCheck> check;    // the scene's own fiducials, when it has any
  std::string scene_path, json_path, svg_path, html_path;
};

Result<PlanningRunSummary> RunPlanning(const PlanningRunOptions& options);

}  // namespace soi::planning
