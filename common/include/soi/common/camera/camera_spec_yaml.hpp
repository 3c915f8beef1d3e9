// CameraSpec as a YAML file, with errors that name the file, line and field:
//
//   format_version: 1
//   model: paraboloid_nontelecentric
//   width: 1024
//   height: 1024
//   parameters: {focal_radius: 500, cx: 511.5, cy: 511.5, pinhole_distance: 0.25}
//
// The spec is checked by building the model (CreateCameraModel), so a file that loads is one
// the factory accepts. Thread-safe: free functions without shared state.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/config/yaml.hpp"
#include "soi/common/core/status.hpp"

namespace soi::camera {

// Reads the spec from a map node (the keys above); errors are recorded in the node's document.
CameraSpec ParseCameraSpec(const config::Node& node);

// Loads and validates a camera file. kParseError / kInvalidArgument / kUnsupported messages
// start with "file:line:column: field:".
Result<CameraSpec> LoadCameraSpec(const std::filesystem::path& path);
// The same for text in memory; `name` stands for the file name in messages.
Result<CameraSpec> LoadCameraSpecString(std::string_view text, const std::string& name);

// The YAML text LoadCameraSpec reads back to `spec` (parameters in name order, full precision).
std::string CameraSpecToYaml(const CameraSpec& spec);

}  // namespace soi::camera
