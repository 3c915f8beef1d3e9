// Fiducial planning (docs/fiducial-planning.md): where to mount fiducials so that every walkable
// viewpoint sees enough of them and its pose error bound (host/errormodel) meets a target, with
// as few fiducials as it can. The constraints are the companion work's: the number of fiducials
// visible from a viewpoint, their distances (through the camera's detection footprint and the
// error model) and the angles pairs subtend (through the error model).
//
//   candidates  mounting places along every wall (every `spacing` metres, at each height),
//               facing into the room;
//   viewpoints  a grid over the walkable region at the camera height;
//   visibility  the cart's own prediction (cart/tracking VisibilityPredictor: sight lines
//               against the walls, range, view angle, footprint in pixels);
//   the plan    start from every candidate (a superset of any per-region placement), then remove
//               fiducials in priority order (the most widely seen first: the most redundant)
//               while every viewpoint still meets its constraints, until none can go.
// A viewpoint that misses the target even with every candidate is reported and left out of the
// constraints. The uniform placement to compare with: every k-th candidate along each wall, for
// the largest k that still meets the same constraints.
//
// Not thread-safe; each call uses the threads it is given.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/fiducial/visibility.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::planning {

using geom::Vec2d;
using geom::Vec3d;

struct PlannerOptions {
  double target_bound_m = 0.03;  // every viewpoint's error bound at most this
  int min_visible = 3;           // fiducials every viewpoint must see
  double pixel_bound_px = 1.0;   // detection error bound (the error model's)
  double fiducial_bound_m = 0.01;
  double candidate_spacing_m = 0.5;
  std::vector<double> mount_heights_m = {0.9, 1.3};
  double tag_size_m = 0.2;
  // How far a tag's face stands out of its wall (scene::Fiducial::mount_depth); candidates are
  // on the wall plane plus this.
  double mount_depth_m = 0.0;
  std::string family = "tag36h11";
  double viewpoint_spacing_m = 0.4;
  double camera_height_m = 1.6;
  // The smallest tag (shortest projected edge, px) the live tracker finds, measured
  // (fiducial::kReliableFootprintPx: 73-88 % found at 12-14 px, under half below 11).
  double min_footprint_px = fiducial::kReliableFootprintPx;
  int threads = 2;
  Status Validate() const;  // Ok, or InvalidArgument naming the field
};

struct Candidate {
  Vec3d position;
  Vec3d normal;      // facing into the room
  int wall = -1;     // index into FloorPlan::walls()
  double along = 0;  // distance along that wall, metres
};

struct ViewpointResult {
  Vec2d position;
  int visible = 0;
  double bound_m = 0;  // infinite when unbounded
  bool ok = false;
};

struct Placement {
  std::vector<int> chosen;  // candidate indices
  std::vector<ViewpointResult> viewpoints;
  int unachievable = 0;      // viewpoints that fail even with every candidate (left out)
  double worst_bound_m = 0;  // over the achievable viewpoints
  double median_bound_m = 0;
  bool meets = false;  // every achievable viewpoint meets the constraints
};

struct PlanResult {
  std::vector<Candidate> candidates;
  Placement planned;
  Placement uniform;  // the sparsest every-k-th placement that meets the constraints
  int uniform_step = 0;
  double seconds = 0;
};

using ProgressFn =
    std::function<void(const std::string& stage, std::size_t done, std::size_t total)>;

std::vector<Candidate> CandidatesAlongWalls(const scene::Scene& scene, const PlannerOptions& o);
std::vector<Vec2d> ViewpointGrid(const scene::Scene& scene, const PlannerOptions& o);

// Evaluates `chosen` candidates at every viewpoint (bound and visibility; `left_out` viewpoints
// are not counted in `meets`).
Placement Evaluate(const scene::Scene& scene, const camera::CameraModel& camera,
                   const std::vector<Candidate>& candidates, const std::vector<int>& chosen,
                   const std::vector<Vec2d>& viewpoints, const PlannerOptions& o,
                   const std::vector<bool>& left_out = {});

Result<PlanResult> PlanFiducials(const scene::Scene& scene, const camera::CameraModel& camera,
                                 const PlannerOptions& o, const ProgressFn& progress = {});

// What the scene's own fiducials give the cart at every viewpoint of the grid, with the
// planner's visibility (footprint, walls, range) and bound through `camera`: how much of the
// floor sees no tag, one, two or more, and meets the target bound.
struct FiducialCheck {
  Placement placement;  // the scene's fiducials as the candidates, all chosen
  int viewpoints = 0, none = 0, one = 0, two_or_more = 0, within_target = 0;
  // Enough for a capture: at most 5 % of the viewpoints without a tag (odometry carries the cart
  // across such gaps; one tag's corners fix the pose) and at least half with two or more. The
  // gallery at 512 px is just inside (2.8 % and 61 %) and its capture holds the live pose to
  // 15.5 mm. The error bound is reported, not required: a capture's poses come from the bundle.
  bool Enough() const { return none * 20 <= viewpoints && two_or_more * 2 >= viewpoints; }
};
Result<FiducialCheck> CheckSceneFiducials(const scene::Scene& scene,
                                          const camera::CameraModel& camera,
                                          const PlannerOptions& o);

// The scene's fiducials replaced by the chosen candidates (ids from 0, the options' family and
// size), for writing the scene file the simulator and the cart read.
std::vector<scene::Fiducial> ToFiducials(const std::vector<Candidate>& candidates,
                                         const std::vector<int>& chosen, const PlannerOptions& o);

}  // namespace soi::planning
