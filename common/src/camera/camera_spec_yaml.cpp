#include "soi/common/camera/camera_spec_yaml.hpp"

#include <cstdio>
#include <sstream>

namespace soi::camera {

namespace {

Result<CameraSpec> FromDocument(const config::Document& doc) {
  SOI_ASSIGN_OR_RETURN(const int version, doc.CheckFormatVersion({CameraSpec::kFormatVersion}));
  const config::Node root = doc.root();
  CameraSpec spec = ParseCameraSpec(root);
  spec.format_version = version;
  SOI_RETURN_IF_ERROR(doc.status());
  // The factory knows each model's parameters and ranges; its message names the parameter,
  // which is located at its key when the file has it, else at `parameters` / `model`.
  auto model = CreateCameraModel(spec);
  if (!model.ok()) {
    std::string path = "model";
    for (const auto& [name, value] : spec.parameters) {
      if (model.status().message().find("'" + name + "'") != std::string::npos)
        path = "parameters." + name;
    }
    if (path == "model" && root.Has("parameters") &&
        model.status().message().find("parameter") != std::string::npos)
      path = "parameters";
    return Status(model.status().code(), config::LocatedMessage(doc.file(), doc.visited(), path,
                                                                model.status().message()));
  }
  return spec;
}

}  // namespace

CameraSpec ParseCameraSpec(const config::Node& node) {
  CameraSpec spec;
  if (!node.ExpectMap({"format_version", "model", "width", "height", "parameters"})) return spec;
  std::vector<std::string_view> names;
  for (const char* n : CameraModelNames()) names.emplace_back(n);
  const config::Node model = node.Required("model", "a camera model name");
  if (model.defined()) spec.model = names[model.AsEnumIndex(names)];
  spec.width = static_cast<int>(node.Integer("width", 1, 65535));
  spec.height = static_cast<int>(node.Integer("height", 1, 65535));
  const config::Node params = node["parameters"];
  if (params.defined() && !params.IsNull()) {
    if (!params.IsMap()) {
      params.ErrorExpected("a map of parameter name to number");
    } else {
      for (const auto& [name, value] : params.Entries())
        spec.parameters[name] = value.AsNumber(config::NumberSpec::Any());
    }
  }
  return spec;
}

Result<CameraSpec> LoadCameraSpec(const std::filesystem::path& path) {
  SOI_ASSIGN_OR_RETURN(config::Document doc, config::Document::LoadFile(path));
  return FromDocument(doc);
}

Result<CameraSpec> LoadCameraSpecString(std::string_view text, const std::string& name) {
  SOI_ASSIGN_OR_RETURN(config::Document doc, config::Document::LoadString(text, name));
  return FromDocument(doc);
}

std::string CameraSpecToYaml(const CameraSpec& spec) {
  std::ostringstream out;
  out << "format_version: " << spec.format_version << "\nmodel: " << spec.model
      << "\nwidth: " << spec.width << "\nheight: " << spec.height << "\nparameters:\n";
  for (const auto& [name, value] : spec.parameters) {
    char buf[64];
    if (std::snprintf(buf, sizeof(buf), "%.17g", value) < 0) buf[0] = '\0';
    out << "  " << name << ": " << buf << "\n";
  }
  return out.str();
}

}  // namespace soi::camera
