#include "soi/common/run/run.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "soi/common/camera/camera_spec_json.hpp"

namespace soi::run {

namespace fs = std::filesystem;
using geom::SE3d;
using geom::Vec3d;

Result<SE3d> PoseFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("position") || !j.contains("quaternion"))
    return InvalidArgument(where + ": expected an object with position and quaternion");
  const nlohmann::json& p = j["position"];
  const nlohmann::json& q = j["quaternion"];
  if (!p.is_array() || p.size() != 3 || !q.is_array() || q.size() != 4)
    return InvalidArgument(where + ": expected position [x, y, z] and quaternion [w, x, y, z]");
  double v[7];
  for (int i = 0; i < 7; ++i) {
    const nlohmann::json& e = i < 3 ? p[i] : q[i - 3];
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      return InvalidArgument(where + ": expected finite numbers in position and quaternion");
    v[i] = e.get<double>();
  }
  Eigen::Quaterniond quat(v[3], v[4], v[5], v[6]);
  if (std::abs(quat.norm() - 1.0) > 1e-6) {
    return InvalidArgument(where + ": quaternion of norm " + std::to_string(quat.norm()) +
                           ": expected a unit quaternion");
  }
  return SE3d(quat.normalized(), Vec3d(v[0], v[1], v[2]));
}

std::vector<FramePose> LivePoses(const dataset::DatasetReader& reader, int step,
                                 std::size_t* without_pose) {
  std::vector<FramePose> out;
  step = std::max(1, step);
  if (without_pose != nullptr) *without_pose = 0;
  for (std::size_t k = 0; k < reader.frame_count(); k += static_cast<std::size_t>(step)) {
    const dataset::FrameRecord& r = reader.record(k);
    if ((r.flags & dataset::kFlagPoseInvalid) != 0) {
      if (without_pose != nullptr) ++*without_pose;
      continue;
    }
    const Eigen::Quaterniond q(r.orientation[0], r.orientation[1], r.orientation[2],
                               r.orientation[3]);
    out.push_back({k, r.frame_number,
                   SE3d(q.normalized(), Vec3d(r.position[0], r.position[1], r.position[2]))});
  }
  return out;
}

Result<std::vector<FramePose>> BundlePoses(const dataset::DatasetReader& reader,
                                           const fs::path& bundle_json, int step) {
  std::ifstream f(bundle_json);
  if (!f) return IoError("cannot read " + bundle_json.string());
  nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  const std::string src = bundle_json.string();
  if (j.is_discarded()) return Corrupt(src + ": not JSON");
  if (!j.is_object() || j.value("format", "") != "soi-bundle")
    return InvalidArgument(src + ": format: expected \"soi-bundle\"");
  if (!j.contains("frames") || !j["frames"].is_array())
    return InvalidArgument(src + ": frames: expected an array");
  std::map<std::uint64_t, std::size_t> index_of;
  for (std::size_t k = 0; k < reader.frame_count(); ++k)
    index_of[reader.record(k).frame_number] = k;
  std::vector<FramePose> out;
  const nlohmann::json& frames = j["frames"];
  step = std::max(1, step);
  for (std::size_t i = 0; i < frames.size(); i += static_cast<std::size_t>(step)) {
    const std::string where = src + ": frames[" + std::to_string(i) + "]";
    if (!frames[i].is_object() || !frames[i].contains("frame_number") ||
        !frames[i]["frame_number"].is_number_unsigned())
      return InvalidArgument(where + ": frame_number: expected an unsigned integer");
    const auto n = frames[i]["frame_number"].get<std::uint64_t>();
    const auto it = index_of.find(n);
    if (it == index_of.end()) {
      return InvalidArgument(where + ": frame_number " + std::to_string(n) +
                             " is not in the dataset " + reader.dir().string());
    }
    SOI_ASSIGN_OR_RETURN(const SE3d T, PoseFromJson(frames[i], where));
    out.push_back({it->second, n, T});
  }
  return out;
}

Result<Run> OpenRun(const fs::path& dir, const PoseSource& poses) {
  Run run;
  SOI_ASSIGN_OR_RETURN(run.reader, dataset::DatasetReader::Open(dir));
  SOI_ASSIGN_OR_RETURN(run.spec, camera::CameraSpecFromJson(
                                     run.reader->metadata().camera_intrinsics,
                                     (dir / "metadata.json").string() + ": camera_intrinsics"));
  auto cam = camera::CreateCameraModel(run.spec);
  if (!cam.ok()) return cam.status().WithContext(dir.string());
  run.camera = std::move(cam.value());
  if (poses.bundle_json.empty()) {
    run.poses = LivePoses(*run.reader, poses.step, &run.frames_without_pose);
  } else {
    SOI_ASSIGN_OR_RETURN(run.poses, BundlePoses(*run.reader, poses.bundle_json, poses.step));
  }
  return run;
}

}  // namespace soi::run
