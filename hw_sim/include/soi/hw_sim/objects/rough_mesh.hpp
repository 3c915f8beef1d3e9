// The rough model a close-up gets (ar-vdgm-vdtm, Fig. 4): the simulator's true object mesh
// degraded the way an automatic reconstruction is, with missing and extra volume (a smooth
// random offset along the normals, positive and negative in patches), false high-frequency
// detail (per-vertex noise), holes, and a missing part (a cap cut flat). The truth stays here;
// the host gets only the degraded mesh (an OBJ file), and the truth scores it.
//
// Pure function of its inputs and the seed; thread-safe.
#pragma once

#include <cstdint>
#include <string>

#include "soi/common/core/status.hpp"
#include "soi/common/scene/object_mesh.hpp"

namespace soi::sim {

struct RoughMeshOptions {
  double offset_m = 0.006;         // amplitude of the smooth offset field (dilation / erosion)
  int offset_bumps = 6;            // its patches
  double bias_m = 0.0;             // a uniform dilation (> 0) or erosion (< 0) on top
  double noise_m = 0.0015;         // per-vertex noise along the normal
  int holes = 2;                   // patches of faces removed
  double hole_radius_frac = 0.12;  // of the object's largest extent
  double missing_cap_frac =
      0.12;  // the cap beyond this fraction of the extent is cut flat; 0: none
  std::uint64_t seed = 1;
  Status Validate() const;  // kInvalidArgument naming the field
};

struct RoughMeshReport {
  int vertices = 0, faces = 0, faces_removed = 0, vertices_cut = 0;
  double rms_offset_m = 0;  // of the moved vertices from their true positions
  std::string ToString() const;
};

// kInvalidArgument for bad options or an empty mesh.
Result<scene::TriangleMesh> DegradeMesh(const scene::TriangleMesh& truth,
                                        const RoughMeshOptions& options,
                                        RoughMeshReport* report = nullptr);

}  // namespace soi::sim
