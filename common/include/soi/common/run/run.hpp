// A capture run as the host stages open it: the dataset, its camera (metadata.camera_intrinsics)
// and a pose for each frame, either the live poses the cart recorded or a bundle adjustment's
// (`soi bundle`'s bundle.json, format soi-bundle). One place for what compress, export, render,
// track and the error model all start with; errors name the file, the entry and the field.
//
// Thread-safety: free functions without shared state; a Run is a plain value (its reader is
// not thread-safe, see dataset/reader.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::run {

// The pose of one dataset frame (by its index in the reader).
struct FramePose {
  std::size_t index = 0;
  std::uint64_t frame_number = 0;
  geom::SE3d T_world_camera;
};

// Every `step`-th frame's live pose (step >= 1; smaller counts as 1). A frame the cart flagged
// without a pose (kFlagPoseInvalid: no fix) has none to give and is left out; `without_pose`, when
// given, counts those frames.
std::vector<FramePose> LivePoses(const dataset::DatasetReader& reader, int step = 1,
                                 std::size_t* without_pose = nullptr);
// The poses of a bundle.json for the frames of `reader` it names, every `step`-th of them.
Result<std::vector<FramePose>> BundlePoses(const dataset::DatasetReader& reader,
                                           const std::filesystem::path& bundle_json, int step = 1);
// {"position": [x, y, z], "quaternion": [w, x, y, z]}: finite, the quaternion of unit norm.
Result<geom::SE3d> PoseFromJson(const nlohmann::json& j, const std::string& where);

// Which poses a run opens with.
struct PoseSource {
  std::filesystem::path bundle_json;  // empty: the live poses
  int step = 1;                       // every step-th frame (of the dataset or of the bundle)
};

struct Run {
  std::unique_ptr<dataset::DatasetReader> reader;
  camera::CameraSpec spec;
  std::unique_ptr<camera::CameraModel> camera;
  std::vector<FramePose> poses;
  std::size_t frames_without_pose = 0;  // live poses: frames flagged without one, left out
};

// Opens DIR (a dataset directory), its camera and its poses. kNotFound / kIoError / kCorrupt
// from the dataset, kParseError or the model's error for the camera ("DIR/metadata.json:
// camera_intrinsics..."), the bundle's errors for its file and entry.
Result<Run> OpenRun(const std::filesystem::path& dir, const PoseSource& poses = {});

}  // namespace soi::run
