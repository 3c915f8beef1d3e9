// One representative camera per model, shared by the camera tests and the camera benchmark
// (no test framework here, so benchmarks can include it).
#pragma once

#include <vector>

#include "soi/common/camera/camera_model.hpp"

namespace soi::camera::testing {

inline CameraSpec ParaboloidSpec() {
  return {"paraboloid", 1, 1024, 1024, {{"focal_radius", 512}, {"cx", 511.5}, {"cy", 511.5}}};
}

// A misaligned, distorted non-telecentric camera (S1-like mirror, lens 0.25 m away).
inline CameraSpec NonTelecentricSpec() {
  return {"paraboloid_nontelecentric",
          1,
          1024,
          1024,
          {{"focal_radius", 500},
           {"cx", 510.25},
           {"cy", 514.5},
           {"aspect", 1.01},
           {"k1", 0.02},
           {"k2", -0.005},
           {"mirror_h", 0.0167},
           {"pinhole_distance", 0.25},
           {"tilt_x", 0.01},
           {"tilt_y", -0.02},
           {"offset_x", 0.001},
           {"offset_y", -0.0005},
           {"offset_z", 0.002}}};
}

inline CameraSpec MeiSpec() {
  return {"mei",
          1,
          1024,
          1024,
          {{"fx", 520},
           {"fy", 515},
           {"s", 0.3},
           {"cx", 512},
           {"cy", 510},
           {"xi", 0.95},
           {"k1", -0.05},
           {"k2", 0.01},
           {"p1", 1e-4},
           {"p2", -2e-4}}};
}

inline CameraSpec PinholeSpec() {
  return {"pinhole_radtan",
          1,
          640,
          480,
          {{"fx", 500},
           {"fy", 505},
           {"cx", 320},
           {"cy", 240},
           {"k1", -0.2},
           {"k2", 0.05},
           {"p1", 1e-3},
           {"p2", -5e-4},
           {"k3", 0.001}}};
}

inline std::vector<CameraSpec> AllSpecs() {
  return {ParaboloidSpec(), NonTelecentricSpec(), MeiSpec(), PinholeSpec()};
}

}  // namespace soi::camera::testing
