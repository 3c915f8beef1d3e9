#include "soi/common/camera/camera_spec_json.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

namespace soi::camera {

nlohmann::json CameraSpecToJson(const CameraSpec& spec) {
  return {{"format_version", spec.format_version},
          {"model", spec.model},
          {"width", spec.width},
          {"height", spec.height},
          {"parameters", spec.parameters}};
}

Result<CameraSpec> CameraSpecFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) return ParseError(where + ": expected an object");
  CameraSpec spec;
  if (const auto v = j.find("format_version"); v != j.end()) {
    if (!v->is_number_integer()) return ParseError(where + ".format_version: expected an integer");
    if (v->get<int>() != CameraSpec::kFormatVersion) {
      return Unsupported(fmt::format("{}.format_version: {} (this build reads version {})", where,
                                     v->dump(), CameraSpec::kFormatVersion));
    }
  }
  const auto model = j.find("model");
  if (model == j.end() || !model->is_string()) {
    return ParseError(where + ".model: expected a model name");
  }
  spec.model = model->get<std::string>();
  for (const char* key : {"width", "height"}) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number_integer() || it->get<long long>() <= 0 ||
        it->get<long long>() > 1 << 20) {
      return ParseError(fmt::format("{}.{}: expected a positive integer", where, key));
    }
    (std::string(key) == "width" ? spec.width : spec.height) = it->get<int>();
  }
  const auto params = j.find("parameters");
  if (params == j.end() || !params->is_object()) {
    return ParseError(where + ".parameters: expected an object of name: value");
  }
  for (const auto& [name, value] : params->items()) {
    if (!value.is_number()) {
      return ParseError(fmt::format("{}.parameters.{}: expected a number", where, name));
    }
    spec.parameters[name] = value.get<double>();
  }
  // CreateCameraModel checks names, ranges and defaults.
  auto cam = CreateCameraModel(spec);
  if (!cam.ok()) return cam.status().WithContext(where);
  return cam.value()->Spec();
}

}  // namespace soi::camera
