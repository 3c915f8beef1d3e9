#include "soi/common/scene/stages.hpp"

#include <array>

namespace soi::scene {
namespace {

constexpr std::array<std::string_view, static_cast<std::size_t>(Stage::kCount)> kNames = {
    "capture",
    "calibration",
    "tracking",
    "bundle adjustment",
    "error model",
    "fiducial planning",
    "proxy registration",
    "compression",
    "prefetch",
    "reconstruction",
    "globalized features",
    "VDGM/VDTM object close-ups",
    "spacetime tetrahedra",
};

// Stages with code in this tree. A stage the scene needs but that has none is reported as "not
// implemented", never as running.
constexpr bool Implemented(Stage stage) {
  switch (stage) {
    default: return true;
  }
}

constexpr auto kAll = [] {
  std::array<Stage, static_cast<std::size_t>(Stage::kCount)> all{};
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<Stage>(i);
  return all;
}();

StageDecision DecideNeed(Stage stage, const Capabilities& caps) {
  auto run = [&](std::string why) { return StageDecision{stage, true, true, std::move(why)}; };
  auto skip = [&](std::string why) { return StageDecision{stage, false, true, std::move(why)}; };
  const bool tags = caps.fiducials != FiducialKind::kNone;
  // A dynamic scene is filmed by a rig of still, uncalibrated video cameras and rendered by
  // spacetime tetrahedra from their videos: the cart's stages have nothing to work on.
  const std::string rig = "scene is dynamic: filmed by a rig of still video cameras";
  switch (stage) {
    case Stage::kCapture:
      return caps.dynamic ? run("a dynamic scene is filmed by a rig of video cameras")
                          : run("every scene is captured");
    case Stage::kCalibration:
      return caps.dynamic ? skip("scene is dynamic: spacetime tetrahedra need no calibration")
                          : run("every camera is calibrated");
    case Stage::kTracking:
      if (caps.dynamic) return skip(rig);
      return tags ? run("the scene has fiducials to track") : skip("scene has no fiducials");
    case Stage::kBundleAdjustment:
      if (caps.dynamic) return skip(rig);
      return tags ? run("fiducial observations constrain the poses")
                  : skip("scene has no fiducials to adjust");
    case Stage::kErrorModel:
      if (caps.dynamic) return skip(rig);
      return tags ? run("error bounds come from fiducial observations")
                  : skip("scene has no fiducials to bound errors with");
    case Stage::kFiducialPlanning:
      if (caps.dynamic) return skip(rig);
      return tags ? run("the scene uses fiducials") : skip("scene uses no fiducials");
    case Stage::kProxyRegistration:
      if (caps.dynamic) return skip(rig);
      return caps.has_proxy ? run("the scene has a proxy") : skip("scene has no proxy");
    case Stage::kCompression:
      return caps.dynamic ? skip("scene is dynamic: the cameras' own video files are rendered")
                          : run("captured images are always compressed");
    case Stage::kPrefetch:
      return caps.dynamic ? skip("scene is dynamic: no walkthrough of a sea")
                          : run("walkthroughs stream from the compressed tree");
    case Stage::kReconstruction:
      return caps.dynamic ? skip("scene is dynamic: spacetime tetrahedra render its novel views")
                          : run("novel views are always reconstructed");
    case Stage::kGlobalizedFeatures:
      return caps.dynamic
                 ? skip("scene is dynamic; spacetime correspondences replace globalized features")
                 : run("static scene");
    case Stage::kObjectCloseUps:
      return caps.close_up_objects ? run("the scene has close-up objects")
                                   : skip("scene has no close-up objects");
    case Stage::kSpacetimeTetrahedra:
      return caps.dynamic ? run("scene is dynamic") : skip("scene is static");
    case Stage::kCount: break;
  }
  return skip("unknown stage");
}

StageDecision Decide(Stage stage, const Capabilities& caps) {
  StageDecision d = DecideNeed(stage, caps);
  if (d.run && !Implemented(stage)) {
    d.run = false;
    d.implemented = false;
  }
  return d;
}

}  // namespace

bool StageImplemented(Stage stage) {
  return Implemented(stage);
}

std::string_view StageName(Stage stage) {
  const auto i = static_cast<std::size_t>(stage);
  return i < kNames.size() ? kNames[i] : std::string_view("unknown stage");
}

std::optional<Stage> StageFromName(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) return static_cast<Stage>(i);
  }
  return std::nullopt;
}

std::span<const Stage> AllStages() {
  return kAll;
}

std::string StageDecision::ToString() const {
  if (!implemented)
    return std::string(StageName(stage)) + ": not implemented (the scene needs it: " + reason + ")";
  return std::string(StageName(stage)) + (run ? ": runs (" + reason + ")" : ": skipped, " + reason);
}

bool StagePlan::Runs(Stage stage) const {
  for (const auto& d : decisions) {
    if (d.stage == stage) return d.run;
  }
  return false;
}

std::vector<Stage> StagePlan::Running() const {
  std::vector<Stage> out;
  for (const auto& d : decisions) {
    if (d.run) out.push_back(d.stage);
  }
  return out;
}

std::vector<StageDecision> StagePlan::Skipped() const {
  std::vector<StageDecision> out;
  for (const auto& d : decisions) {
    if (!d.run && d.implemented) out.push_back(d);
  }
  return out;
}

std::vector<StageDecision> StagePlan::NotImplemented() const {
  std::vector<StageDecision> out;
  for (const auto& d : decisions) {
    if (!d.implemented) out.push_back(d);
  }
  return out;
}

std::string StagePlan::ToString() const {
  std::string out;
  for (const auto& d : decisions) out += d.ToString() + "\n";
  return out;
}

StagePlan PlanStages(const Capabilities& caps, std::span<const Stage> stages) {
  StagePlan plan;
  for (Stage s : stages) plan.decisions.push_back(Decide(s, caps));
  return plan;
}

}  // namespace soi::scene
