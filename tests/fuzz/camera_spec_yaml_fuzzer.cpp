// Camera spec files come from users (soi-sim --camera, calibration output): any bytes must load
// or fail cleanly, and a spec that loads must build its model and write back to itself.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "soi/common/camera/camera_spec_yaml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto spec = soi::camera::LoadCameraSpecString(text, "fuzz.yaml");
  if (!spec.ok()) return 0;
  if (!soi::camera::CreateCameraModel(*spec).ok()) std::abort();
  auto back = soi::camera::LoadCameraSpecString(soi::camera::CameraSpecToYaml(*spec), "back.yaml");
  if (!back.ok() || back->model != spec->model || back->width != spec->width ||
      back->height != spec->height || back->parameters != spec->parameters)
    std::abort();
  return 0;
}
