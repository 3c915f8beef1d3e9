// A multi-video capture as the crew brings it home (docs/spacetime.md, "Multi-video capture
// directory"): rig.json (the layout, every camera's video and its tape-measured position, the
// point the cameras were aimed at, where the clap was made) and the videos. Nothing here is
// truth: truth/ beside it is for scoring only and is never read by this library.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::spacetime {

struct RigCameraEntry {
  std::string name;
  std::filesystem::path video;  // absolute (resolved against the directory)
  int row = 0, column = 0;
  geom::Vec3d position = geom::Vec3d::Zero();  // measured
};

struct Rig {
  std::filesystem::path dir;
  std::string scene;
  std::string layout;  // arc, row, grid (as written: a hint for the manifold's dimension)
  int rows = 1, columns = 1;
  geom::Vec3d target = geom::Vec3d::Zero();
  std::optional<geom::Vec3d> sound_source;  // where the clap was made, if noted
  double position_sigma_m = 0;              // the measurements' stated uncertainty (1 sigma)
  std::vector<RigCameraEntry> cameras;      // cameras[0] is the reference (clock, colours)
};

// Reads DIR/rig.json. Errors name the file and the field, and what was expected.
Result<Rig> LoadRig(const std::filesystem::path& dir);
// The same from text (the fuzzer); `dir` resolves the video paths.
Result<Rig> ParseRig(const std::string& text, const std::filesystem::path& dir);

}  // namespace soi::spacetime
