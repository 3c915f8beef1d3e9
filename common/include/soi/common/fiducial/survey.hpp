// The fiducial map as the building was surveyed: what the cart tracks against and what the
// bundle adjustment takes as its prior. A scene file is the building's truth; nothing on the
// estimation path reads its tag poses. A survey is the operator's measurement of them (tape and
// laser measure), with the survey's stated accuracy, written by hand or, for a simulated
// building, by `soi-sim survey` (docs/fiducial-map.md).
//
//   format_version: 1
//   name: office, surveyed 2026-03-02
//   scene: office                 # the building the map is of (a note; not read as truth)
//   sigma_position_m: 0.01        # 1-sigma per axis of every position ...
//   sigma_normal_deg: 1.0         # ... and of every facing direction
//   fiducials:
//     - {family: tag36h11, id: 0, position: [1.0, 0, 0.9], normal: [0, 1, 0], size: 0.2}
//     - {family: tag36h11, id: 7, position: [4, 2, 1], normal: [-1, 0, 0], size: 0.2,
//        sigma_position_m: 0.05}  # a tag measured less well says so
//
// Entries use the scene file's fiducial syntax (docs/scene-format.md) plus the two per-tag
// sigmas. Plain value types, not synchronised.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/fiducial/fiducial_map.hpp"
#include "soi/common/scene/fiducial_entry.hpp"
#include "soi/common/scene/scene.hpp"

namespace soi::fiducial {

inline constexpr int kFiducialSurveyFormatVersion = 1;

struct SurveyedFiducial {
  scene::Fiducial tag;            // the pose as surveyed
  double sigma_position_m = 0;    // 1-sigma per axis
  double sigma_rotation_rad = 0;  // 1-sigma of the facing direction
};

struct FiducialSurvey {
  std::string name;
  std::string scene;  // the building it maps, as the file says
  double sigma_position_m = 0.01;
  double sigma_normal_deg = 1.0;
  std::vector<SurveyedFiducial> fiducials;

  std::vector<scene::Fiducial> Tags() const;
  Result<FiducialMap> Map() const { return FiducialMap::FromFiducials(Tags()); }
  // A dataset metadata's `fiducials` (docs/dataset-format.md): each tag as surveyed, with its
  // quaternion and sigmas, the bundle adjustment's prior.
  nlohmann::json MetadataFiducials() const;
  // The index of (family, id), or -1.
  int Find(scene::TagFamily family, int id) const;
};

// Reads and validates a survey file. Errors name file, line, column and field: a missing or
// malformed entry, a sigma that is not positive, a repeated (family, id), an empty list.
Result<FiducialSurvey> LoadFiducialSurvey(const std::filesystem::path& path);
// The same from text; `name` stands for the file in messages.
Result<FiducialSurvey> ParseFiducialSurvey(std::string_view text, const std::string& name);
// The file LoadFiducialSurvey reads back (positions to 0.1 mm, normals to 1e-6).
std::string FiducialSurveyYaml(const FiducialSurvey& survey);

}  // namespace soi::fiducial
