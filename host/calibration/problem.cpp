#include "soi/host/calibration/problem.hpp"

#include <fmt/format.h>

#include <cmath>

#include "soi/common/camera/camera_spec_json.hpp"

namespace soi::calib {

namespace {

bool Finite(const Vec2d& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y());
}

Result<Vec3d> ReadVec3(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) return ParseError(where + ": expected [x, y, z]");
  Vec3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[static_cast<size_t>(i)].is_number()) {
      return ParseError(fmt::format("{}[{}]: expected a number", where, i));
    }
    v[i] = j[static_cast<size_t>(i)].get<double>();
    if (!std::isfinite(v[i])) return ParseError(fmt::format("{}[{}]: not finite", where, i));
  }
  return v;
}

Result<double> ReadPositive(const nlohmann::json& j, const char* key, double fallback,
                            const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end()) return fallback;
  if (!it->is_number() || !(it->get<double>() > 0) || !std::isfinite(it->get<double>())) {
    return ParseError(fmt::format("{}.{}: expected a positive number", where, key));
  }
  return it->get<double>();
}

}  // namespace

bool CalibrationProblem::AddObservation(const Observation& o) {
  if (!Finite(o.pixel) || !std::isfinite(o.sigma_px)) {
    ++rejected.non_finite;
    return false;
  }
  if (!(o.sigma_px > 0)) {
    ++rejected.bad_sigma;
    return false;
  }
  if (o.frame < 0 || o.frame >= static_cast<int>(frames.size()) || o.fiducial < 0 ||
      o.fiducial >= static_cast<int>(fiducials.size()) || o.corner < 0 ||
      o.corner >= kCornersPerTag) {
    ++rejected.bad_index;
    return false;
  }
  observations.push_back(o);
  return true;
}

int CalibrationProblem::FindFiducial(const std::string& family, int id) const {
  for (size_t i = 0; i < fiducials.size(); ++i) {
    if (fiducials[i].id == id && fiducials[i].family == family) return static_cast<int>(i);
  }
  return -1;
}

std::vector<int> CalibrationProblem::ObservationsPerFrame() const {
  std::vector<int> n(frames.size(), 0);
  for (const Observation& o : observations) ++n[static_cast<size_t>(o.frame)];
  return n;
}

std::vector<int> CalibrationProblem::ObservationsPerFiducial() const {
  std::vector<int> n(fiducials.size(), 0);
  for (const Observation& o : observations) ++n[static_cast<size_t>(o.fiducial)];
  return n;
}

Result<std::vector<FiducialPrior>> FiducialsFromJson(const nlohmann::json& j,
                                                     const std::string& source,
                                                     const DatasetLoadOptions& options) {
  if (!j.is_array()) return ParseError(source + ": fiducials: expected a list");
  std::vector<FiducialPrior> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const nlohmann::json& f = j[i];
    const std::string where = fmt::format("{}: fiducials[{}]", source, i);
    if (!f.is_object()) return ParseError(where + ": expected an object");
    FiducialPrior p;
    const auto fam = f.find("family");
    if (fam == f.end() || !fam->is_string()) {
      return ParseError(where + ".family: expected a family name");
    }
    p.family = fam->get<std::string>();
    const auto id = f.find("id");
    if (id == f.end() || !id->is_number_integer() || id->get<int>() < 0) {
      return ParseError(where + ".id: expected a non-negative integer");
    }
    p.id = id->get<int>();
    const auto size = f.find("size");
    if (size == f.end() || !size->is_number() || !(size->get<double>() > 0)) {
      return ParseError(where + ".size: expected a positive edge length in metres");
    }
    p.size = size->get<double>();
    if (!f.contains("position")) return ParseError(where + ".position: missing");
    SOI_ASSIGN_OR_RETURN(const Vec3d position, ReadVec3(f["position"], where + ".position"));
    SOI_ASSIGN_OR_RETURN(p.sigma_position_m, ReadPositive(f, "sigma_position_m",
                                                          options.default_sigma_position_m, where));
    SOI_ASSIGN_OR_RETURN(
        p.sigma_rotation_rad,
        ReadPositive(f, "sigma_rotation_rad", options.default_sigma_rotation_rad, where));
    if (f.contains("quaternion")) {
      const nlohmann::json& q = f["quaternion"];
      if (!q.is_array() || q.size() != 4 || !std::all_of(q.begin(), q.end(), [](const auto& v) {
            return v.is_number() && std::isfinite(v.template get<double>());
          })) {
        return ParseError(where + ".quaternion: expected [w, x, y, z]");
      }
      Eigen::Quaterniond qq(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                            q[3].get<double>());
      if (!(qq.norm() > 1e-9)) return ParseError(where + ".quaternion: zero quaternion");
      p.T_world_tag = SE3d(qq, position);
    } else if (f.contains("normal")) {
      SOI_ASSIGN_OR_RETURN(const Vec3d n, ReadVec3(f["normal"], where + ".normal"));
      if (!(n.norm() > 1e-9)) return ParseError(where + ".normal: zero vector");
      p.T_world_tag = TagPoseFromNormal(position, n);
    } else {
      p.T_world_tag = SE3d::Translation(position);
      p.orientation_known = false;
      p.sigma_rotation_rad = options.guessed_orientation_sigma_rad;
    }
    for (const FiducialPrior& q : out) {
      if (q.id == p.id && q.family == p.family) {
        return ParseError(fmt::format("{}: duplicate fiducial {} {}", where, p.family, p.id));
      }
    }
    out.push_back(p);
  }
  return out;
}

std::vector<std::string> FiducialFamilies(const std::vector<FiducialPrior>& fiducials) {
  std::vector<std::string> families;
  for (const FiducialPrior& f : fiducials) {
    if (std::find(families.begin(), families.end(), f.family) == families.end())
      families.push_back(f.family);
  }
  return families;
}

Result<CalibrationProblem> ProblemFromDataset(const dataset::DatasetReader& reader,
                                              const DatasetLoadOptions& options) {
  const std::string source = (reader.dir() / dataset::kMetadataFileName).string();
  CalibrationProblem problem;
  SOI_ASSIGN_OR_RETURN(problem.camera,
                       camera::CameraSpecFromJson(reader.metadata().camera_intrinsics,
                                                  source + ": camera_intrinsics"));
  SOI_ASSIGN_OR_RETURN(problem.fiducials,
                       FiducialsFromJson(reader.metadata().fiducials, source, options));
  const std::vector<std::string> families = FiducialFamilies(problem.fiducials);
  for (size_t k = 0; k < reader.frame_count(); ++k) {
    const dataset::FrameRecord& r = reader.record(k);
    if (options.skip_pose_invalid && (r.flags & dataset::kFlagPoseInvalid) != 0) continue;
    Frame f;
    f.frame_number = r.frame_number;
    const Eigen::Quaterniond q(r.orientation[0], r.orientation[1], r.orientation[2],
                               r.orientation[3]);
    const Vec3d t(r.position[0], r.position[1], r.position[2]);
    if (!(q.norm() > 1e-9) || !t.allFinite() || !q.coeffs().allFinite()) {
      return ParseError(fmt::format("{}: record {} (frame {}): position/orientation not a pose",
                                    reader.dir().string(), k, r.frame_number));
    }
    f.T_world_camera = SE3d(q, t);
    f.has_odometry =
        std::isfinite(r.odom_x) && std::isfinite(r.odom_y) && std::isfinite(r.odom_theta);
    f.odometry = {r.odom_x, r.odom_y, r.odom_theta};
    problem.frames.push_back(f);
    const int frame = static_cast<int>(problem.frames.size()) - 1;
    const std::vector<dataset::FiducialDetection>* detections = &r.detections;
    if (options.detections != nullptr) {
      const auto it = options.detections->find(r.frame_number);
      if (it == options.detections->end()) {
        return ParseError(fmt::format(
            "{}: record {} (frame {}): not in the detections file (made for another dataset?)",
            reader.dir().string(), k, r.frame_number));
      }
      detections = &it->second;
    }
    for (const dataset::FiducialDetection& d : *detections) {
      const int fid = d.family_id < families.size()
                          ? problem.FindFiducial(families[d.family_id], static_cast<int>(d.tag_id))
                          : -1;
      if (fid < 0) {
        problem.rejected.unknown_fiducial += kCornersPerTag;
        continue;
      }
      for (int c = 0; c < kCornersPerTag; ++c) {
        Observation o;
        o.frame = frame;
        o.fiducial = fid;
        o.corner = c;
        o.pixel = {d.corners[static_cast<size_t>(2 * c)],
                   d.corners[static_cast<size_t>(2 * c + 1)]};
        o.sigma_px = options.detection_sigma_px;
        problem.AddObservation(o);
      }
    }
  }
  // Tags without a surveyed orientation face the mean of the cameras that see them (a wall tag
  // faces into its room); the loose rotation prior lets the images correct it.
  std::vector<Vec3d> sum(problem.fiducials.size(), Vec3d::Zero());
  std::vector<int> count(problem.fiducials.size(), 0);
  for (const Observation& o : problem.observations) {
    sum[static_cast<size_t>(o.fiducial)] +=
        problem.frames[static_cast<size_t>(o.frame)].T_world_camera.translation();
    ++count[static_cast<size_t>(o.fiducial)];
  }
  for (size_t i = 0; i < problem.fiducials.size(); ++i) {
    FiducialPrior& f = problem.fiducials[i];
    if (f.orientation_known || count[i] == 0) continue;
    Vec3d n = sum[i] / count[i] - f.T_world_tag.translation();
    n.z() = 0;
    if (n.norm() > 1e-6) f.T_world_tag = TagPoseFromNormal(f.T_world_tag.translation(), n);
  }
  return problem;
}

Result<CalibrationProblem> MergeRuns(const std::vector<CalibrationProblem>& runs,
                                     const std::vector<std::string>& names) {
  if (runs.empty()) return InvalidArgument("MergeRuns: no runs");
  CalibrationProblem out;
  out.camera = runs[0].camera;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const CalibrationProblem& p = runs[r];
    const std::string name = r < names.size() ? names[r] : fmt::format("run {}", r);
    if (p.camera.model != out.camera.model || p.camera.width != out.camera.width ||
        p.camera.height != out.camera.height) {
      return InvalidArgument(fmt::format(
          "{}: camera {} {}x{}, but {} has {} {}x{}: one camera per fit", name, p.camera.model,
          p.camera.width, p.camera.height, names.empty() ? std::string("the first run") : names[0],
          out.camera.model, out.camera.width, out.camera.height));
    }
    const int frame0 = static_cast<int>(out.frames.size());
    const int fid0 = static_cast<int>(out.fiducials.size());
    out.frames.insert(out.frames.end(), p.frames.begin(), p.frames.end());
    out.fiducials.insert(out.fiducials.end(), p.fiducials.begin(), p.fiducials.end());
    for (Observation o : p.observations) {
      o.frame += frame0;
      o.fiducial += fid0;
      out.observations.push_back(o);
    }
    out.rejected.non_finite += p.rejected.non_finite;
    out.rejected.bad_sigma += p.rejected.bad_sigma;
    out.rejected.unknown_fiducial += p.rejected.unknown_fiducial;
    out.rejected.bad_index += p.rejected.bad_index;
  }
  return out;
}

Result<CalibrationProblem> LoadProblem(const std::filesystem::path& dataset_dir,
                                       const DatasetLoadOptions& options) {
  SOI_ASSIGN_OR_RETURN(auto reader, dataset::DatasetReader::Open(dataset_dir));
  return ProblemFromDataset(*reader, options);
}

}  // namespace soi::calib
