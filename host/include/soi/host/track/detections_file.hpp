// The detections file (`soi track`'s output, docs/tracking-offline.md): the merged fiducial
// detections of a capture dataset by frame, as `soi bundle` and `soi calibrate` read them. Its own
// library (soi::track_file) so that a reader, or the parser's fuzzer, needs nothing of the
// tracker or the calibration.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/dataset/record.hpp"

namespace soi::track {

inline constexpr const char* kDetectionsFormat = "soi-detections";
inline constexpr int kDetectionsVersion = 1;

// The merged detections by frame number, as the calibration loader takes them.
struct DetectionsFile {
  std::uint64_t frame_count = 0;
  std::vector<std::string> families;
  std::map<std::uint64_t, std::vector<dataset::FiducialDetection>> by_frame;
  std::int64_t live = 0, offline = 0;  // merged detections by source
};
// Parses the file's JSON text; errors name `source` and the field ("frames[3].detections[0]
// .corners: expected 8 finite numbers").
Result<DetectionsFile> ParseDetectionsFile(const std::string& text, const std::string& source);
Result<DetectionsFile> ReadDetectionsFile(const std::filesystem::path& path);

// One detection as the file holds it (family_id, id, corners, centre, decision_margin), and
// back; `where` names it in errors, `families` bounds family_id. Floats round-trip exactly.
nlohmann::json DetectionToJson(const dataset::FiducialDetection& d);
Result<dataset::FiducialDetection> ParseDetection(const nlohmann::json& d, std::size_t families,
                                                  const std::string& where);

}  // namespace soi::track
