// libFuzzer harness: arbitrary bytes as a batch's plan.json (soi batch resume reads it back).
// The parser may not crash or throw; a plan that parses has stages with plain-word names and
// tasks with a command.
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "soi/host/batch/batch.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto plan = soi::batch::ParsePlan(text, "fuzz/plan.json");
  if (!plan.ok()) return 0;
  for (const auto& stage : plan->stages) {
    if (stage.name.empty() || stage.name.find('/') != std::string::npos) __builtin_trap();
    for (const auto& task : stage.tasks)
      if (task.argv.empty()) __builtin_trap();
  }
  return 0;
}
