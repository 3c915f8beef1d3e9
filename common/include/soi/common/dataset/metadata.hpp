// The dataset directory's metadata file (metadata.json) and file names. The sections are opaque
// JSON this layer stores and returns as given: the camera and tracking code own their meaning.
// Value types and free functions; thread-safe.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "soi/common/core/status.hpp"
#include "soi/common/dataset/file_layer.hpp"

namespace soi::dataset {

inline constexpr int kMetadataFormatVersion = 1;
inline constexpr const char* kMetadataFormatName = "soi-dataset";
inline constexpr const char* kMetadataFileName = "metadata.json";
inline constexpr const char* kIndexFileName = "index.bin";

// "segment-000042.bin" for id 42.
std::string SegmentFileName(uint32_t segment_id);

struct Metadata {
  int format_version = kMetadataFormatVersion;
  std::string software_version;
  nlohmann::json camera_intrinsics = nlohmann::json::object();  // must be an object
  nlohmann::json floor_plan;                                    // any JSON, null when absent
  nlohmann::json fiducials = nlohmann::json::array();           // any JSON
  nlohmann::json config = nlohmann::json::object();             // any JSON

  bool operator==(const Metadata&) const = default;
};

nlohmann::json MetadataToJson(const Metadata& m);
// Validates the format name and version (an unknown version is kUnsupported) and the section
// types; `source` names the file in messages.
Result<Metadata> MetadataFromJson(const nlohmann::json& j, const std::string& source);

// Writes DIR/metadata.json atomically (temp file, fsync, rename, directory fsync).
Status WriteMetadata(const std::filesystem::path& dir, const Metadata& m,
                     FileLayer& files = PosixFileLayer());
Result<Metadata> ReadMetadata(const std::filesystem::path& dir);

}  // namespace soi::dataset
