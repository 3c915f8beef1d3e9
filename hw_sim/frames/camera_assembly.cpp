#include "soi/hw_sim/frames/camera_assembly.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>

#include "soi/common/camera/camera_compare.hpp"

namespace soi::sim {

namespace {

// A normal draw truncated at 3 sigma by rejection (a part outside that fails inspection).
double Draw(std::mt19937_64& rng, double sigma) {
  if (sigma == 0) return 0;
  std::normal_distribution<double> n(0.0, 1.0);
  for (;;) {
    const double z = n(rng);
    if (std::abs(z) <= 3.0) return z * sigma;
  }
}

Result<double> NominalParameter(const camera::CameraSpec& s, const char* name) {
  const auto it = s.parameters.find(name);
  if (it == s.parameters.end())
    return InvalidArgument(std::string("nominal camera: no parameter '") + name + "'");
  return it->second;
}

}  // namespace

AssemblyTolerances AssemblyTolerances::Ideal() {
  AssemblyTolerances t;
  t.principal_point_frac = t.focal_frac = t.aspect = t.k1 = 0;
  t.tilt_deg = t.offset_m = t.offset_z_m = 0;
  t.pinhole_distance_m = std::numeric_limits<double>::infinity();
  t.pinhole_distance_sigma_m = 0;
  return t;
}

bool AssemblyTolerances::IsIdeal() const {
  return principal_point_frac == 0 && focal_frac == 0 && aspect == 0 && k1 == 0 && tilt_deg == 0 &&
         offset_m == 0 && offset_z_m == 0 && std::isinf(pinhole_distance_m);
}

Status AssemblyTolerances::Validate() const {
  const auto sigma = [](const char* field, double v, double max) -> Status {
    if (!(v >= 0 && v <= max))
      return InvalidArgument(std::string(field) + ": expected a sigma in [0, " +
                             std::to_string(max) + "], got " + std::to_string(v));
    return Status::Ok();
  };
  SOI_RETURN_IF_ERROR(sigma("principal_point_frac", principal_point_frac, 0.05));
  SOI_RETURN_IF_ERROR(sigma("focal_frac", focal_frac, 0.05));
  SOI_RETURN_IF_ERROR(sigma("aspect", aspect, 0.02));
  SOI_RETURN_IF_ERROR(sigma("k1", k1, 0.05));
  SOI_RETURN_IF_ERROR(sigma("tilt_deg", tilt_deg, 2.0));
  SOI_RETURN_IF_ERROR(sigma("offset_m", offset_m, 0.005));
  SOI_RETURN_IF_ERROR(sigma("offset_z_m", offset_z_m, 0.005));
  SOI_RETURN_IF_ERROR(sigma("mirror_h_m", mirror_h_m, 1.0));
  if (!(mirror_h_m > 0)) return InvalidArgument("mirror_h_m: expected a positive size (metres)");
  if (IsIdeal()) return Status::Ok();
  // The pupil must stay well below the mirror (3 sigma included) for the model to hold.
  if (!(pinhole_distance_m > 0) || !std::isfinite(pinhole_distance_m) ||
      !(pinhole_distance_sigma_m >= 0) ||
      pinhole_distance_m - 3 * pinhole_distance_sigma_m < 2 * mirror_h_m) {
    return InvalidArgument("pinhole_distance_m: expected a finite distance whose 3-sigma range (" +
                           std::to_string(pinhole_distance_sigma_m) +
                           " m sigma) stays beyond twice mirror_h_m");
  }
  return Status::Ok();
}

Result<AssemblyTolerances> ParseAssembly(const std::string& name) {
  if (name == "typical") return AssemblyTolerances{};
  if (name == "ideal") return AssemblyTolerances::Ideal();
  return InvalidArgument("camera assembly '" + name +
                         "': expected typical (a hand-assembled mirror and lens) or ideal (the "
                         "nominal paraboloid exactly)");
}

Result<camera::CameraSpec> AssembleCamera(const camera::CameraSpec& nominal,
                                          const AssemblyTolerances& t, std::uint64_t seed) {
  SOI_RETURN_IF_ERROR(t.Validate());
  if (nominal.model != "paraboloid")
    return InvalidArgument("nominal camera: model '" + nominal.model +
                           "', expected the ideal paraboloid the mirror is designed as");
  SOI_RETURN_IF_ERROR(camera::CreateCameraModel(nominal).status().WithContext("nominal camera"));
  if (t.IsIdeal()) return nominal;
  SOI_ASSIGN_OR_RETURN(const double f, NominalParameter(nominal, "focal_radius"));
  SOI_ASSIGN_OR_RETURN(const double cx, NominalParameter(nominal, "cx"));
  SOI_ASSIGN_OR_RETURN(const double cy, NominalParameter(nominal, "cy"));
  const auto field = nominal.parameters.find("max_field_angle_deg");
  const double max_field = field == nominal.parameters.end() ? 90.0 : field->second;

  std::mt19937_64 rng(seed);
  const double deg = std::numbers::pi / 180.0;
  const double w = nominal.width;
  camera::CameraSpec s;
  s.model = "paraboloid_nontelecentric";
  s.width = nominal.width;
  s.height = nominal.height;
  // Draw order is part of the format: a seed gives the same camera in every release.
  s.parameters["cx"] = cx + Draw(rng, t.principal_point_frac * w);
  s.parameters["cy"] = cy + Draw(rng, t.principal_point_frac * w);
  s.parameters["focal_radius"] = f * (1.0 + Draw(rng, t.focal_frac));
  s.parameters["aspect"] = 1.0 + Draw(rng, t.aspect);
  s.parameters["k1"] = Draw(rng, t.k1);
  s.parameters["k2"] = 0.0;
  s.parameters["tilt_x"] = Draw(rng, t.tilt_deg * deg);
  s.parameters["tilt_y"] = Draw(rng, t.tilt_deg * deg);
  s.parameters["offset_x"] = Draw(rng, t.offset_m);
  s.parameters["offset_y"] = Draw(rng, t.offset_m);
  s.parameters["offset_z"] = Draw(rng, t.offset_z_m);
  s.parameters["pinhole_distance"] = t.pinhole_distance_m + Draw(rng, t.pinhole_distance_sigma_m);
  s.parameters["mirror_h"] = t.mirror_h_m;
  s.parameters["max_field_angle_deg"] = max_field;
  SOI_RETURN_IF_ERROR(camera::CreateCameraModel(s).status().WithContext("assembled camera"));
  return s;
}

Result<camera::CameraSpec> AssembledNominalCamera(int width, int height,
                                                  const std::string& assembly, std::uint64_t seed,
                                                  std::string* report) {
  SOI_ASSIGN_OR_RETURN(const AssemblyTolerances tolerances, ParseAssembly(assembly));
  const camera::CameraSpec nominal = camera::NominalParaboloidSpec(width, height);
  SOI_ASSIGN_OR_RETURN(camera::CameraSpec spec, AssembleCamera(nominal, tolerances, seed));
  if (report != nullptr) {
    report->clear();
    const Result<camera::CameraDifference> diff = camera::CompareCameras(nominal, spec);
    if (diff.ok() && !tolerances.IsIdeal()) {
      char line[160];
      std::snprintf(line, sizeof line,
                    "a %s mirror assembly, %.1f px RMS (%.1f px at most) from the nominal "
                    "paraboloid",
                    assembly.c_str(), diff->rms_px, diff->max_px);
      *report = line;
    }
  }
  return spec;
}

}  // namespace soi::sim
