#include "soi/common/dataset/metadata.hpp"

#include <cstdio>

#include "file_io.hpp"

namespace soi::dataset {

std::string SegmentFileName(uint32_t segment_id) {
  char name[32];
  const int n = std::snprintf(name, sizeof(name), "segment-%06u.bin", segment_id);
  return n > 0 ? std::string(name) : std::string();
}

nlohmann::json MetadataToJson(const Metadata& m) {
  nlohmann::json j;
  j["format"] = kMetadataFormatName;
  j["format_version"] = m.format_version;
  j["software_version"] = m.software_version;
  j["camera_intrinsics"] = m.camera_intrinsics;
  j["floor_plan"] = m.floor_plan;
  j["fiducials"] = m.fiducials;
  j["config"] = m.config;
  return j;
}

Result<Metadata> MetadataFromJson(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) return ParseError(source + ": top level is not a JSON object");
  const auto format = j.find("format");
  if (format == j.end() || !format->is_string() || *format != kMetadataFormatName) {
    return ParseError(source + ": field \"format\" must be the string \"" +
                      std::string(kMetadataFormatName) + "\"");
  }
  const auto version = j.find("format_version");
  if (version == j.end() || !version->is_number_integer()) {
    return ParseError(source + ": field \"format_version\" is missing or not an integer");
  }
  if (*version != kMetadataFormatVersion) {
    return Unsupported(source + ": format_version " + version->dump() +
                       " is not supported (this build reads version " +
                       std::to_string(kMetadataFormatVersion) + ")");
  }
  Metadata m;
  m.format_version = version->get<int>();
  const auto sw = j.find("software_version");
  if (sw == j.end() || !sw->is_string()) {
    return ParseError(source + ": field \"software_version\" is missing or not a string");
  }
  m.software_version = sw->get<std::string>();
  const auto intr = j.find("camera_intrinsics");
  if (intr == j.end() || !intr->is_object()) {
    return ParseError(source + ": field \"camera_intrinsics\" is missing or not an object");
  }
  m.camera_intrinsics = *intr;
  m.floor_plan = j.value("floor_plan", nlohmann::json());
  m.fiducials = j.value("fiducials", nlohmann::json::array());
  m.config = j.value("config", nlohmann::json::object());
  return m;
}

Status WriteMetadata(const std::filesystem::path& dir, const Metadata& m, FileLayer& files) {
  if (!m.camera_intrinsics.is_object()) {
    return InvalidArgument("metadata: camera_intrinsics must be a JSON object");
  }
  return io::WriteFileAtomic(files, dir / kMetadataFileName, MetadataToJson(m).dump(2) + "\n");
}

Result<Metadata> ReadMetadata(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / kMetadataFileName;
  SOI_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, io::ReadWholeFile(path));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes.begin(), bytes.end());
  } catch (const nlohmann::json::parse_error& e) {
    return ParseError(path.string() + ": not valid JSON at byte " + std::to_string(e.byte) + ": " +
                      e.what());
  }
  return MetadataFromJson(j, path.string());
}

}  // namespace soi::dataset
