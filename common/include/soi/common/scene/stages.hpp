// The pipeline's stages and the plan a scene implies (docs/architecture.md, "The spine"): a scene
// declares what it has, the pipeline runs only the stages it needs, and says why it skips the
// others
// ("spacetime tetrahedra: skipped, scene is static").
//
// To add a stage: add it to Stage before kCount, name it in StageName, give its rule in
// PlanStages, and say in StageImplemented whether it has code. Value types and pure functions;
// thread-safe.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace soi::scene {

enum class Stage {
  kCapture,
  kCalibration,
  kTracking,
  kBundleAdjustment,
  kErrorModel,
  kFiducialPlanning,
  kProxyRegistration,
  kCompression,
  kPrefetch,
  kReconstruction,
  kGlobalizedFeatures,
  kObjectCloseUps,  // VDGM + VDTM close-ups of objects
  kSpacetimeTetrahedra,
  kCount,
};

// "bundle adjustment", "VDGM/VDTM object close-ups", ...
std::string_view StageName(Stage stage);
std::optional<Stage> StageFromName(std::string_view name);
// Every stage, in pipeline order.
std::span<const Stage> AllStages();

enum class FiducialKind { kNone, kTag36h11, kTagStandard41h12 };

// What a scene declares it has (scene files: the `capabilities` section).
struct Capabilities {
  bool dynamic = false;           // things move: a time axis, spacetime rendering
  bool has_proxy = false;         // a coarse polygonal proxy of the scene exists
  bool close_up_objects = false;  // objects to view close up (VDGM/VDTM)
  FiducialKind fiducials = FiducialKind::kNone;
};

// Whether this build has code for `stage`.
bool StageImplemented(Stage stage);

struct StageDecision {
  Stage stage;
  bool run = true;  // the pipeline runs it: needed and implemented
  // False for a stage the scene needs that has no code yet (run is then false too).
  bool implemented = true;
  std::string reason;  // why it is needed or skipped, in words for a report
  // "spacetime tetrahedra: skipped, scene is static" / "capture: runs (...)" /
  // "globalized features: not implemented (the scene needs it: static scene)"
  std::string ToString() const;
};

struct StagePlan {
  std::vector<StageDecision> decisions;  // in the order asked for
  bool Runs(Stage stage) const;
  std::vector<Stage> Running() const;
  std::vector<StageDecision> Skipped() const;         // not needed by the scene
  std::vector<StageDecision> NotImplemented() const;  // needed, but without code
  std::string ToString() const;                       // one decision per line
};

// The decision for each of `stages` (all of them by default) for a scene with `caps`.
StagePlan PlanStages(const Capabilities& caps, std::span<const Stage> stages = AllStages());

}  // namespace soi::scene
