// Surveyed fiducial map harness: YAML text in memory -> parse + validate -> write -> parse again.
// Must not crash, hang or leak on any input; a map that parses must read back after writing.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "soi/common/fiducial/survey.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (64u << 10)) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto survey = soi::fiducial::ParseFiducialSurvey(text, "fuzz.yaml");
  if (!survey.ok()) return 0;
  auto back =
      soi::fiducial::ParseFiducialSurvey(soi::fiducial::FiducialSurveyYaml(*survey), "back.yaml");
  if (!back.ok() || back->fiducials.size() != survey->fiducials.size()) std::abort();
  return 0;
}
