// Scene loader harness: YAML text in memory -> parse + validate, then the floor-plan queries.
// Must not crash, hang or leak on any input; errors are the normal outcome.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "soi/common/scene/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (64u << 10)) return 0;  // the size guard itself is tested in the unit tests
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto scene = soi::scene::ParseScene(text, "fuzz.yaml", /*allow_external_files=*/false);
  if (!scene.ok()) return 0;
  const soi::scene::FloorPlan plan(*scene);
  (void)plan.IsWalkable({1, 1});
  (void)plan.Visible({0.5, 0.5}, {3, 2});
  (void)plan.EnvironmentDiagonal();
  (void)scene->Plan().ToString();
  return 0;
}
