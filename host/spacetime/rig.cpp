#include "soi/host/spacetime/rig.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace soi::spacetime {
namespace {

using nlohmann::json;

Status FieldError(const std::string& file, const std::string& field, const std::string& what) {
  return InvalidArgument(fmt::format("{}: field '{}': {}", file, field, what));
}

Result<geom::Vec3d> ReadVec3(const json& j, const std::string& file, const std::string& field) {
  if (!j.is_array() || j.size() != 3)
    return FieldError(file, field, "expected [x, y, z] in metres");
  geom::Vec3d v;
  for (int k = 0; k < 3; ++k) {
    if (!j[static_cast<std::size_t>(k)].is_number() ||
        !std::isfinite(j[static_cast<std::size_t>(k)].get<double>()))
      return FieldError(file, field, "expected three finite numbers");
    v[k] = j[static_cast<std::size_t>(k)].get<double>();
  }
  return v;
}

// Whether j[key] is an integer in [lo, hi], read at 64 bits first so that a huge value cannot
// wrap into the range.
bool IntegerIn(const json& j, const char* key, int lo, int hi) {
  if (!j.contains(key) || !j[key].is_number_integer()) return false;
  if (j[key].is_number_unsigned()) {
    const auto u = j[key].get<std::uint64_t>();
    return u <= static_cast<std::uint64_t>(std::max(hi, 0)) && static_cast<std::int64_t>(u) >= lo;
  }
  const auto v = j[key].get<std::int64_t>();
  return v >= lo && v <= hi;
}

}  // namespace

Result<Rig> ParseRig(const std::string& text, const std::filesystem::path& dir) {
  const std::string file = (dir / "rig.json").string();
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return ParseError(file + ": not valid JSON");
  if (!j.is_object()) return ParseError(file + ": expected a JSON object at the top");
  if (!j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != "soi-multi-video")
    return FieldError(file, "format", "expected \"soi-multi-video\"");
  if (!IntegerIn(j, "version", 1, 1)) return FieldError(file, "version", "expected 1");
  Rig rig;
  rig.dir = dir;
  rig.scene = j.contains("scene") && j["scene"].is_string() ? j["scene"].get<std::string>() : "";
  if (!j.contains("layout") || !j["layout"].is_string())
    return FieldError(file, "layout", "expected \"arc\", \"row\" or \"grid\"");
  rig.layout = j["layout"].get<std::string>();
  if (rig.layout != "arc" && rig.layout != "row" && rig.layout != "grid")
    return FieldError(file, "layout",
                      "expected \"arc\", \"row\" or \"grid\", got \"" + rig.layout + "\"");
  for (const auto& [key, dst] :
       {std::pair{"rows", &rig.rows}, std::pair{"columns", &rig.columns}}) {
    if (!j.contains(key)) continue;
    if (!IntegerIn(j, key, 1, 64)) return FieldError(file, key, "expected an integer 1..64");
    *dst = j[key].get<int>();
  }
  if (!j.contains("target")) return FieldError(file, "target", "missing (the aimed-at point)");
  SOI_ASSIGN_OR_RETURN(rig.target, ReadVec3(j["target"], file, "target"));
  if (j.contains("sound_source")) {
    SOI_ASSIGN_OR_RETURN(geom::Vec3d s, ReadVec3(j["sound_source"], file, "sound_source"));
    rig.sound_source = s;
  }
  if (j.contains("position_sigma_m")) {
    if (!j["position_sigma_m"].is_number() || !(j["position_sigma_m"].get<double>() >= 0) ||
        j["position_sigma_m"].get<double>() > 10)
      return FieldError(file, "position_sigma_m", "expected metres in [0, 10]");
    rig.position_sigma_m = j["position_sigma_m"].get<double>();
  }
  if (!j.contains("cameras") || !j["cameras"].is_array())
    return FieldError(file, "cameras", "expected a list of cameras");
  const json& cams = j["cameras"];
  if (cams.size() < 2 || cams.size() > 64)
    return FieldError(file, "cameras", fmt::format("expected 2..64 cameras, got {}", cams.size()));
  std::set<std::string> names;
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const std::string f = fmt::format("cameras[{}]", i);
    const json& c = cams[i];
    if (!c.is_object()) return FieldError(file, f, "expected an object");
    RigCameraEntry e;
    if (!c.contains("name") || !c["name"].is_string() || c["name"].get<std::string>().empty())
      return FieldError(file, f + ".name", "expected a non-empty string");
    e.name = c["name"].get<std::string>();
    if (!names.insert(e.name).second)
      return FieldError(file, f + ".name", "'" + e.name + "' names two cameras");
    if (!c.contains("video") || !c["video"].is_string())
      return FieldError(file, f + ".video", "expected the video file's path");
    const std::filesystem::path v = c["video"].get<std::string>();
    e.video = v.is_absolute() ? v : dir / v;
    for (const auto& [key, dst] : {std::pair{"row", &e.row}, std::pair{"column", &e.column}}) {
      if (!c.contains(key)) continue;
      if (!IntegerIn(c, key, 0, 63))
        return FieldError(file, f + "." + key, "expected an integer 0..63");
      *dst = c[key].get<int>();
    }
    if (!c.contains("position"))
      return FieldError(file, f + ".position", "missing (the measured camera position)");
    SOI_ASSIGN_OR_RETURN(e.position, ReadVec3(c["position"], file, f + ".position"));
    rig.cameras.push_back(std::move(e));
  }
  return rig;
}

Result<Rig> LoadRig(const std::filesystem::path& dir) {
  const std::filesystem::path p = dir / "rig.json";
  std::ifstream in(p);
  if (!in) {
    return std::filesystem::exists(p)
               ? IoError(p.string() + ": cannot open for reading")
               : NotFound(p.string() +
                          ": no such file (a multi-video capture directory has "
                          "rig.json and videos/)");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseRig(ss.str(), dir);
}

}  // namespace soi::spacetime
