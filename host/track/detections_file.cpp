#include "soi/host/track/detections_file.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace soi::track {

Result<dataset::FiducialDetection> ParseDetection(const nlohmann::json& d, std::size_t families,
                                                  const std::string& dw) {
  if (!d.is_object()) return ParseError(dw + ": expected an object");
  dataset::FiducialDetection det;
  if (!d.contains("family_id") || !d["family_id"].is_number_unsigned() ||
      d["family_id"].get<std::uint64_t>() >= families) {
    return ParseError(fmt::format("{}.family_id: expected an index below {}", dw, families));
  }
  det.family_id = static_cast<std::uint16_t>(d["family_id"].get<std::uint64_t>());
  if (!d.contains("id") || !d["id"].is_number_unsigned() ||
      d["id"].get<std::uint64_t>() > 0xffffffffu) {
    return ParseError(dw + ".id: expected a tag id");
  }
  det.tag_id = static_cast<std::uint32_t>(d["id"].get<std::uint64_t>());
  const auto floats = [&](const char* name, std::size_t count, float* dst) -> Status {
    if (!d.contains(name) || !d[name].is_array() || d[name].size() != count) {
      return ParseError(fmt::format("{}.{}: expected {} finite numbers", dw, name, count));
    }
    for (std::size_t c = 0; c < count; ++c) {
      const nlohmann::json& v = d[name][c];
      if (!v.is_number() || !std::isfinite(v.get<double>()) || std::abs(v.get<double>()) > 1e9) {
        return ParseError(fmt::format("{}.{}[{}]: expected a finite number", dw, name, c));
      }
      dst[c] = static_cast<float>(v.get<double>());
    }
    return Status::Ok();
  };
  SOI_RETURN_IF_ERROR(floats("corners", 8, det.corners.data()));
  SOI_RETURN_IF_ERROR(floats("centre", 2, det.centre.data()));
  if (d.contains("decision_margin")) {
    const nlohmann::json& m = d["decision_margin"];
    if (!m.is_number() || !std::isfinite(m.get<double>())) {
      return ParseError(dw + ".decision_margin: expected a finite number");
    }
    det.decision_margin = static_cast<float>(m.get<double>());
  }
  return det;
}

nlohmann::json DetectionToJson(const dataset::FiducialDetection& d) {
  return {{"family_id", d.family_id},
          {"id", d.tag_id},
          {"corners", d.corners},
          {"centre", d.centre},
          {"decision_margin", d.decision_margin}};
}

Result<DetectionsFile> ParseDetectionsFile(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return ParseError(fmt::format("{}: not JSON: {}", source, e.what()));
  }
  if (!j.is_object()) return ParseError(source + ": expected an object");
  if (!j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != kDetectionsFormat) {
    return ParseError(fmt::format("{}: format: expected \"{}\"", source, kDetectionsFormat));
  }
  if (!j.contains("version") || !j["version"].is_number_integer() ||
      j["version"].get<std::int64_t>() != kDetectionsVersion) {
    return ParseError(fmt::format("{}: version: expected {}", source, kDetectionsVersion));
  }
  DetectionsFile out;
  if (!j.contains("frame_count") || !j["frame_count"].is_number_unsigned()) {
    return ParseError(source + ": frame_count: expected a count");
  }
  out.frame_count = j["frame_count"].get<std::uint64_t>();
  if (!j.contains("families") || !j["families"].is_array()) {
    return ParseError(source + ": families: expected a list of names");
  }
  for (std::size_t i = 0; i < j["families"].size(); ++i) {
    const nlohmann::json& f = j["families"][i];
    if (!f.is_string())
      return ParseError(fmt::format("{}: families[{}]: expected a name", source, i));
    out.families.push_back(f.get<std::string>());
  }
  if (!j.contains("frames") || !j["frames"].is_array()) {
    return ParseError(source + ": frames: expected a list");
  }
  const nlohmann::json& frames = j["frames"];
  if (frames.size() != out.frame_count) {
    return ParseError(fmt::format("{}: frames: {} entries, frame_count says {}", source,
                                  frames.size(), out.frame_count));
  }
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string where = fmt::format("{}: frames[{}]", source, i);
    const nlohmann::json& f = frames[i];
    if (!f.is_object()) return ParseError(where + ": expected an object");
    if (!f.contains("frame") || !f["frame"].is_number_unsigned()) {
      return ParseError(where + ".frame: expected a frame number");
    }
    const std::uint64_t number = f["frame"].get<std::uint64_t>();
    if (!f.contains("detections") || !f["detections"].is_array()) {
      return ParseError(where + ".detections: expected a list");
    }
    if (f["detections"].size() > dataset::kMaxDetections) {
      return ParseError(fmt::format("{}.detections: more than {}", where, dataset::kMaxDetections));
    }
    std::vector<dataset::FiducialDetection> dets;
    for (std::size_t k = 0; k < f["detections"].size(); ++k) {
      const std::string dw = fmt::format("{}.detections[{}]", where, k);
      const nlohmann::json& d = f["detections"][k];
      SOI_ASSIGN_OR_RETURN(dataset::FiducialDetection det,
                           ParseDetection(d, out.families.size(), dw));
      if (d.contains("source")) {
        const nlohmann::json& src = d["source"];
        if (!src.is_string() ||
            (src.get<std::string>() != "live" && src.get<std::string>() != "offline")) {
          return ParseError(dw + ".source: expected \"live\" or \"offline\"");
        }
        ++(src.get<std::string>() == "live" ? out.live : out.offline);
      }
      dets.push_back(det);
    }
    if (!out.by_frame.emplace(number, std::move(dets)).second) {
      return ParseError(fmt::format("{}.frame: frame {} listed twice", where, number));
    }
  }
  return out;
}

Result<DetectionsFile> ReadDetectionsFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot read detections file " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseDetectionsFile(ss.str(), path.string());
}

}  // namespace soi::track
