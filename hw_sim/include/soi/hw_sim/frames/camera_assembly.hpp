// The simulator's camera as a real mirror assembly is: the nominal ideal paraboloid put together
// from parts with tolerances. A telecentric lens is never perfectly telecentric, the mirror sits
// a little off the lens axis and tilted, the sensor is off centre and the lens distorts, so the
// true camera is the non-telecentric paraboloid (docs/camera-models.md) whose parameters are drawn
// around the nominal values. The cart never sees the result: it works from the nominal spec or
// from a calibration (`soi calibrate intrinsics`); the drawn spec is truth, written only to the
// simulator's truth files for scoring.
//
// Each deviation is a normal draw with the stated sigma, truncated at 3 sigma (parts outside
// that are rejected at assembly). Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <string>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/core/status.hpp"

namespace soi::sim {

// One-sigma deviations of a mirror assembly from its nominal ideal paraboloid. The defaults are
// a hand-assembled cart's (about 6 px RMS from the nominal at 512 px, 1 % of the width, in
// all); `Ideal()` has none.
struct AssemblyTolerances {
  double principal_point_frac = 0.004;  // sensor placement: cx, cy, as a fraction of the width
  double focal_frac = 0.008;            // focal radius (lens-to-mirror distance, pixel pitch)
  double aspect = 0.001;                // fy / fx - 1
  double k1 = 0.01;                     // lens radial distortion at the horizon's radius
  double tilt_deg = 0.02;               // lens axis against the mirror axis, about x and y
  double offset_m = 0.0003;             // mirror focus off the lens axis (x, y)
  double offset_z_m = 0.0005;           // and along it
  // The lens's entrance pupil: a finite distance below the focus (an ideal telecentric lens has
  // it at infinity). Mean and sigma; mirror_h is the mirror's manufactured size, not drawn.
  double pinhole_distance_m = 0.5;
  double pinhole_distance_sigma_m = 0.05;
  double mirror_h_m = 0.0167;

  static AssemblyTolerances Ideal();  // every sigma 0 and a telecentric lens: the nominal camera
  bool IsIdeal() const;
  Status Validate() const;  // InvalidArgument naming the field
};

// Named tolerance sets for the command line: "typical" (the defaults) and "ideal".
Result<AssemblyTolerances> ParseAssembly(const std::string& name);

// The true camera of one assembly, drawn from `seed`. `nominal` must be an ideal paraboloid
// (model "paraboloid"); with ideal tolerances the nominal spec itself is returned. The result is a
// "paraboloid_nontelecentric" spec of the nominal's size and field.
Result<camera::CameraSpec> AssembleCamera(const camera::CameraSpec& nominal,
                                          const AssemblyTolerances& tolerances, std::uint64_t seed);

// The simulator's true camera when no spec is given: the nominal paraboloid of width x height
// assembled with the named tolerances ("typical" or "ideal", as ParseAssembly). `report`, when
// given, gets a line saying how far the assembly is from the nominal (empty for "ideal").
// Errors name the assembly.
Result<camera::CameraSpec> AssembledNominalCamera(int width, int height,
                                                  const std::string& assembly, std::uint64_t seed,
                                                  std::string* report = nullptr);

}  // namespace soi::sim
