// The object capture directory (docs/vdgm.md, "Object capture directory"; `soi-sim
// object-capture` writes one, a user's own capture can be laid out the same way): capture.json
// with the camera, the input views' poses and images, the user cameras' poses and their images
// of the environment, and the rough mesh. Errors name the file and the field or line.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/host/vdgm/close_up.hpp"

namespace soi::vdgm {

struct UserCamera {
  geom::SE3d T_world_camera;
  image::Image background;  // what the camera sees of the environment (kRgb8)
  std::string name;         // "user_000"
};

struct ObjectCapture {
  std::filesystem::path dir;
  std::string object, poses;  // poses: where the poses came from (capture.json's words)
  camera::CameraSpec camera;
  std::vector<InputView> views;  // masks empty: the caller supplies them
  std::vector<UserCamera> users;
  scene::TriangleMesh rough;
};

Result<ObjectCapture> LoadObjectCapture(const std::filesystem::path& dir);

}  // namespace soi::vdgm
