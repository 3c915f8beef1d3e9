// A simulated survey of a scene's fiducials: what an operator with a tape and a laser measure
// would write down (docs/fiducial-map.md). Every tag's position is off by a Gaussian of
// sigma_position_m per axis and its facing by sigma_normal_deg about each in-plane axis; a
// fraction of the tags (at least one when the fraction is above zero) is mis-recorded by a
// blunder of blunder_min_m..blunder_max_m along the wall. The scene stays the truth; the survey
// is the only map the cart and the host see.
#pragma once

#include <cstdint>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/fiducial/survey.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::sim {

struct SurveyOptions {
  double sigma_position_m = 0.01;
  double sigma_normal_deg = 1.0;
  double blunder_fraction = 0.05;  // one tag in twenty
  double blunder_min_m = 0.10;
  double blunder_max_m = 0.30;
  std::uint64_t seed = 1;

  Status Validate() const;
};

// What the survey got wrong, for scoring only (never an input to estimation).
struct SurveyError {
  scene::TagFamily family = scene::TagFamily::kTag36h11;
  int id = 0;
  double position_error_m = 0;
  double normal_error_deg = 0;
  bool blunder = false;
};

struct SimulatedSurvey {
  fiducial::FiducialSurvey survey;
  std::vector<SurveyError> errors;  // one per tag, in the survey's order
};

// kInvalidArgument for invalid options or a scene without fiducials.
Result<SimulatedSurvey> SurveyScene(const scene::Scene& scene, const SurveyOptions& options);

}  // namespace soi::sim
