// CameraSpec as JSON, the form machine-written files carry it in (a dataset's
// metadata.camera_intrinsics, a sea container's camera, the intrinsic fit's report):
//
//   {"format_version": 1, "model": "paraboloid", "width": 1024, "height": 1024,
//    "parameters": {"focal_radius": 500, "cx": 511.5, "cy": 511.5}}
//
// format_version may be absent (files written before it was carried: version 1); any other
// version is refused. Thread-safe: free functions without shared state.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"

namespace soi::camera {

nlohmann::json CameraSpecToJson(const CameraSpec& spec);

// Parses and validates (by building the model, so a spec that parses is one CreateCameraModel
// accepts). `where` names the value in messages, e.g. "RUN/metadata.json: camera_intrinsics";
// kParseError for a wrong shape or type, the model's own error (with `where`) for bad values.
Result<CameraSpec> CameraSpecFromJson(const nlohmann::json& j, const std::string& where);

}  // namespace soi::camera
