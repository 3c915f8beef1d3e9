// soi-sim's truth log (--truth-log, CSV form) for the commands that compare against it: the
// camera's position and heading over time, interpolated at a frame's stamp.
#pragma once

#include <string>
#include <vector>

#include "soi/common/core/stats.hpp"
#include "soi/common/core/status.hpp"

namespace soi::cli {

struct TruthSample {
  double t = 0, x = 0, y = 0, yaw = 0;  // the camera's position and heading
};

// Names the line and column of anything unexpected (kIoError when the file cannot be read).
Result<std::vector<TruthSample>> ReadTruthLog(const std::string& path);
// Linear interpolation (heading on the circle); the end samples outside the log's span.
TruthSample TruthAt(const std::vector<TruthSample>& truth, double t);

}  // namespace soi::cli
